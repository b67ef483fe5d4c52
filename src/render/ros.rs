//! Export to the ROS `nav_msgs/OccupancyGrid` convention.
//!
//! ROS stores an occupancy grid as int8 values, **−1 unknown, 0 free, 100 occupied** (values
//! in between are occupancy probabilities in percent), row-major with x fastest: entry
//! `data[iy · width + ix]` is the cell whose corner nearest the origin lies at
//! `origin + (ix · resolution, iy · resolution)` in the grid's frame, so row 0 is at the
//! origin's y. `info.origin` is the pose of cell (0, 0)'s corner. We export the planar part of
//! that pose (x, y, yaw); [`RosPose2D::quaternion`] gives the orientation ROS wants.
//!
//! The grid lies in the frame named by `frame_id` (by default `"radar"`: the radar frame, x
//! forward, y left) and is produced through a [`BevRenderer`], so the BEV ground-plane
//! assumption applies (see [`crate::render::bev`]).
#![allow(clippy::indexing_slicing, reason = "raster indices come from the raster's own dimensions")]

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::first_return::FirstReturn;
use crate::geometry::PolarGeometry;
use crate::grid::{CellState, ThreeStateGrid};
use crate::grid_renderer::GridRenderer;
use crate::render::bev::{BevGrid, BevRenderer, BevSpec};
use crate::render::polar::hard_state;

/// ROS value of an unknown cell.
pub const ROS_UNKNOWN: i8 = -1;
/// ROS value of a free cell.
pub const ROS_FREE: i8 = 0;
/// ROS value of an occupied cell.
pub const ROS_OCCUPIED: i8 = 100;

/// The ROS int8 value of a cell state.
pub fn ros_value(state: CellState) -> i8 {
    match state {
        CellState::Free => ROS_FREE,
        CellState::Occupied => ROS_OCCUPIED,
        CellState::Unknown => ROS_UNKNOWN,
    }
}

/// A planar pose: position (m) and yaw (rad, counter-clockwise about z) in the grid's frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RosPose2D {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Yaw, rad.
    pub yaw: f64,
}

impl RosPose2D {
    /// The yaw as a unit quaternion `[x, y, z, w]` (ROS `geometry_msgs/Quaternion` order).
    pub fn quaternion(&self) -> [f64; 4] {
        let half = 0.5 * self.yaw;
        [0.0, 0.0, half.sin(), half.cos()]
    }
}

/// A grid in the `nav_msgs/OccupancyGrid` convention (header, `MapMetaData` and data).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RosOccupancyGrid {
    /// `header.frame_id`: the frame the grid lies in.
    pub frame_id: String,
    /// `header.stamp`, s (0 unless set by the caller).
    pub stamp_s: f64,
    /// `info.resolution`, m/cell.
    pub resolution: f32,
    /// `info.width`: cells along x.
    pub width: u32,
    /// `info.height`: cells along y.
    pub height: u32,
    /// `info.origin`: pose of cell (0, 0)'s corner in `frame_id`.
    pub origin: RosPose2D,
    /// Row-major, x fastest, row 0 at the origin's y: −1 unknown, 0 free, 100 occupied.
    pub data: Vec<i8>,
}

impl RosOccupancyGrid {
    /// Convert a BEV grid (same layout) into the ROS convention.
    pub fn from_bev(bev: &BevGrid, frame_id: impl Into<String>) -> Self {
        let mut grid = empty_grid(&bev.spec, frame_id.into());
        grid.data.extend(bev.cells.iter().map(|&s| ros_value(s)));
        grid
    }
    /// Value at cell (ix, iy); `None` outside.
    pub fn get(&self, ix: usize, iy: usize) -> Option<i8> {
        if ix >= self.width as usize {
            return None;
        }
        self.data.get(iy * self.width as usize + ix).copied()
    }
}

fn empty_grid(spec: &BevSpec, frame_id: String) -> RosOccupancyGrid {
    RosOccupancyGrid {
        frame_id,
        stamp_s: 0.0,
        resolution: spec.resolution_m as f32,
        width: spec.width() as u32,
        height: spec.height() as u32,
        origin: RosPose2D { x: spec.x_min, y: spec.y_min, yaw: 0.0 },
        data: Vec::with_capacity(spec.width() * spec.height()),
    }
}

/// Renders first returns or three-state polar grids straight into a [`RosOccupancyGrid`]
/// (through a BEV look-up table built once; no intermediate BEV grid).
#[derive(Clone, Debug)]
pub struct RosExporter {
    bev: BevRenderer,
    frame_id: String,
}

impl RosExporter {
    /// An exporter for a geometry and BEV extent; the grid is labelled `frame_id`.
    pub fn new(geometry: &PolarGeometry, spec: BevSpec, frame_id: impl Into<String>) -> Result<Self> {
        let frame_id = frame_id.into();
        if frame_id.is_empty() {
            return Err(crate::Error::params("ros.frame_id", "must not be empty"));
        }
        Ok(RosExporter { bev: BevRenderer::new(geometry, spec)?, frame_id })
    }
    /// The BEV renderer underneath.
    pub fn bev(&self) -> &BevRenderer {
        &self.bev
    }

    fn write(&self, out: &mut RosOccupancyGrid, value: impl Fn(usize, usize) -> i8) {
        let spec = self.bev.spec();
        let n = spec.width() * spec.height();
        out.frame_id.clone_from(&self.frame_id);
        out.resolution = spec.resolution_m as f32;
        out.width = spec.width() as u32;
        out.height = spec.height() as u32;
        out.origin = RosPose2D { x: spec.x_min, y: spec.y_min, yaw: 0.0 };
        // Reuses the buffer's capacity: no allocation once it has held one grid of this size.
        out.data.resize(n, ROS_UNKNOWN);
        self.bev.gather(&mut out.data, |p| p.map_or(ROS_UNKNOWN, |(r, a)| value(r, a)));
    }
}

impl GridRenderer<FirstReturn> for RosExporter {
    type Output = RosOccupancyGrid;
    fn name(&self) -> &str {
        "ros-occupancy-grid"
    }
    fn allocate(&self) -> RosOccupancyGrid {
        let mut grid = empty_grid(self.bev.spec(), self.frame_id.clone());
        grid.data.resize(self.bev.spec().width() * self.bev.spec().height(), ROS_UNKNOWN);
        grid
    }
    fn render_into(&self, input: &FirstReturn, out: &mut RosOccupancyGrid) -> Result<()> {
        self.bev.check_polar("first return", (input.range_bins(), input.azimuth_bins()))?;
        let bins = input.bins();
        self.write(out, |r, a| ros_value(hard_state(r, bins[a])));
        Ok(())
    }
}

impl GridRenderer<ThreeStateGrid> for RosExporter {
    type Output = RosOccupancyGrid;
    fn name(&self) -> &str {
        "ros-occupancy-grid"
    }
    fn allocate(&self) -> RosOccupancyGrid {
        <Self as GridRenderer<FirstReturn>>::allocate(self)
    }
    fn render_into(&self, input: &ThreeStateGrid, out: &mut RosOccupancyGrid) -> Result<()> {
        self.bev.check_polar("three-state grid", input.dim())?;
        self.write(out, |r, a| ros_value(input.cells[[r, a]]));
        Ok(())
    }
}
