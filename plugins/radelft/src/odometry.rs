//! Odometry topic files: `rosDS/<topic>.topic.json` (radelft.md §8.2; the devkit's
//! `TopicLoader.py` / `messages.py`).
//!
//! The devkit writes one JSON object `{"topic_info": {"name", "msg_type"}, "messages": [ … ]}`,
//! one message per line, each message the ROS message as a dict plus `_timestamp_ns`. The
//! odometry message fields are not documented (§10.5; only `gps_odom` is named), so the
//! plausible ROS shapes are accepted:
//!
//! * time: `_timestamp_ns` (integer, float or decimal string, ns), else `header.stamp`
//!   (`secs`/`nsecs` of ROS 1 or `sec`/`nanosec` of ROS 2);
//! * position: `pose.pose.position` (nav_msgs/Odometry), `pose.position` (PoseStamped),
//!   `position`, or `transform.translation` (TransformStamped), each with `x`, `y`, `z`;
//! * orientation: the sibling `orientation` / `rotation` quaternion `x`, `y`, `z`, `w`.
//!
//! A file that is JSON Lines (one message object per line, no wrapper) is accepted too. A
//! message without a time or a pose is an error that prints the keys found. Messages are
//! sorted by time; **exact duplicate times** keep the first message and are counted
//! ([`OdometryTopic::duplicates_dropped`]).
//!
//! The poses are taken as world ← vehicle (the topic's frame is not documented either).

use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde_json::Value;

use crate::error::RadelftError;

/// An odometry topic read from its file.
#[derive(Clone, Debug)]
pub struct OdometryTopic {
    /// Topic name (from `topic_info.name`, else the file name).
    pub name: String,
    /// Message times, s, strictly increasing.
    pub times: Vec<f64>,
    /// Poses, world ← vehicle.
    pub poses: Vec<Isometry3<f64>>,
    /// Messages dropped because an earlier one had exactly the same time.
    pub duplicates_dropped: usize,
}

fn odo_err(path: &Path, reason: impl Into<String>) -> RadelftError {
    RadelftError::Odometry { path: path.to_path_buf(), reason: reason.into() }
}

fn keys(v: &Value) -> String {
    match v {
        Value::Object(m) => format!("keys {:?}", m.keys().collect::<Vec<_>>()),
        other => format!("a JSON {}", kind(other)),
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
    }
}

fn path_get<'a>(v: &'a Value, keys: &[&str]) -> Option<&'a Value> {
    keys.iter().try_fold(v, |v, k| v.get(k))
}

fn num(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => s.trim().parse().ok(),
        _ => None,
    }
}

/// Message time in integer nanoseconds where possible (exact duplicate detection).
fn message_time_ns(m: &Value) -> Option<i128> {
    if let Some(t) = m.get("_timestamp_ns") {
        return match t {
            Value::Number(n) => n.as_i64().map(i128::from).or_else(|| n.as_f64().map(|f| f.round() as i128)),
            Value::String(s) => {
                s.trim().parse::<i128>().ok().or_else(|| s.trim().parse::<f64>().ok().map(|f| f.round() as i128))
            }
            _ => None,
        };
    }
    let stamp = path_get(m, &["header", "stamp"])?;
    let s = stamp.get("secs").or_else(|| stamp.get("sec")).and_then(num)?;
    let ns = stamp.get("nsecs").or_else(|| stamp.get("nanosec")).and_then(num).unwrap_or(0.0);
    Some(s as i128 * 1_000_000_000 + ns as i128)
}

fn xyz(v: &Value) -> Option<[f64; 3]> {
    Some([num(v.get("x")?)?, num(v.get("y")?)?, num(v.get("z")?)?])
}

fn message_pose(m: &Value) -> Option<Isometry3<f64>> {
    const CANDIDATES: &[(&[&str], &str)] = &[
        (&["pose", "pose"], "orientation"),
        (&["pose"], "orientation"),
        (&[], "orientation"),
        (&["transform"], "rotation"),
    ];
    for (prefix, rot_key) in CANDIDATES {
        let Some(base) = path_get(m, prefix) else { continue };
        let pos_key = if *rot_key == "rotation" { "translation" } else { "position" };
        let (Some(p), Some(q)) = (base.get(pos_key).and_then(xyz), base.get(*rot_key)) else { continue };
        let (Some(qx), Some(qy), Some(qz), Some(qw)) =
            (q.get("x").and_then(num), q.get("y").and_then(num), q.get("z").and_then(num), q.get("w").and_then(num))
        else {
            continue;
        };
        let quat = Quaternion::new(qw, qx, qy, qz);
        let norm = quat.norm();
        if !(norm.is_finite() && norm > 1e-9) || p.iter().any(|v| !v.is_finite()) {
            return None;
        }
        return Some(Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), UnitQuaternion::from_quaternion(quat)));
    }
    None
}

/// Read an odometry topic file (formats in the module docs).
pub fn read_topic(path: &Path) -> Result<OdometryTopic, RadelftError> {
    let text = std::fs::read_to_string(path).map_err(|source| RadelftError::Io { path: path.to_path_buf(), source })?;
    let (name, messages): (String, Vec<Value>) = match serde_json::from_str::<Value>(&text) {
        Ok(Value::Object(obj)) if obj.contains_key("messages") => {
            let name = obj
                .get("topic_info")
                .and_then(|i| i.get("name"))
                .and_then(Value::as_str)
                .map(str::to_string)
                .unwrap_or_default();
            match obj.get("messages") {
                Some(Value::Array(a)) => (name, a.clone()),
                other => {
                    let found = other.map_or("nothing", kind);
                    return Err(odo_err(path, format!("`messages` is a JSON {found}, expected an array")));
                }
            }
        }
        Ok(Value::Array(a)) => (String::new(), a),
        Ok(other) if text.lines().filter(|l| !l.trim().is_empty()).count() <= 1 => {
            return Err(odo_err(
                path,
                format!("expected `{{\"topic_info\": …, \"messages\": [ … ]}}`, found {}", keys(&other)),
            ))
        }
        _ => {
            // JSON Lines: one message per line.
            let mut out = Vec::new();
            for (i, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
                let v: Value = serde_json::from_str(line).map_err(|e| {
                    odo_err(path, format!("neither one JSON document nor JSON Lines: line {}: {e}", i + 1))
                })?;
                out.push(v);
            }
            (String::new(), out)
        }
    };
    let name = if name.is_empty() {
        path.file_name().and_then(|n| n.to_str()).unwrap_or("").trim_end_matches(".topic.json").to_string()
    } else {
        name
    };
    let mut rows: Vec<(i128, Isometry3<f64>)> = Vec::with_capacity(messages.len());
    for (i, m) in messages.iter().enumerate() {
        let t = message_time_ns(m).ok_or_else(|| {
            odo_err(path, format!("message {i}: no time (`_timestamp_ns` or `header.stamp`); it has {}", keys(m)))
        })?;
        let pose = message_pose(m).ok_or_else(|| {
            odo_err(
                path,
                format!(
                    "message {i}: no pose (pose.pose.position/orientation, pose.position/orientation, \
                     position/orientation or transform.translation/rotation with x, y, z[, w]); it has {}{}",
                    keys(m),
                    m.get("pose").map(|p| format!(", pose has {}", keys(p))).unwrap_or_default()
                ),
            )
        })?;
        rows.push((t, pose));
    }
    if rows.is_empty() {
        return Err(odo_err(path, "no messages"));
    }
    rows.sort_by_key(|r| r.0); // stable: the first of equal times stays first
    let before = rows.len();
    rows.dedup_by_key(|r| r.0);
    Ok(OdometryTopic {
        name,
        times: rows.iter().map(|r| r.0 as f64 * 1e-9).collect(),
        poses: rows.iter().map(|r| r.1).collect(),
        duplicates_dropped: before - rows.len(),
    })
}

/// Write a topic file in the devkit's layout (one message per line, nav_msgs/Odometry shape,
/// `_timestamp_ns`): for fixtures and converters.
pub fn write_topic(path: &Path, name: &str, times_ns: &[i64], poses: &[Isometry3<f64>]) -> Result<(), RadelftError> {
    let mut s = format!(
        "{{\"topic_info\": {{\"name\": {}, \"msg_type\": \"nav_msgs/Odometry\"}}, \"messages\": [\n",
        serde_json::to_string(name).unwrap_or_else(|_| "\"\"".into())
    );
    for (i, (t, p)) in times_ns.iter().zip(poses).enumerate() {
        let q = p.rotation.quaternion();
        let m = serde_json::json!({
            "_timestamp_ns": t,
            "header": {"frame_id": "odom"},
            "pose": {"pose": {
                "position": {"x": p.translation.x, "y": p.translation.y, "z": p.translation.z},
                "orientation": {"x": q.i, "y": q.j, "z": q.k, "w": q.w}
            }}
        });
        s.push_str(&m.to_string());
        s.push_str(if i + 1 < times_ns.len() { ",\n" } else { "\n" });
    }
    s.push_str("]}\n");
    std::fs::write(path, s).map_err(|source| RadelftError::Io { path: path.to_path_buf(), source })
}
