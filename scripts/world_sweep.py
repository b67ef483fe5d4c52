#!/usr/bin/env python3
"""Issue-11 world targets over many seeds: does beating `cfar-ism` take radar evidence?

For every seed, simulates the compact 7-scene dataset at the issue's size (100 frames per
scene, `training/sim_data.json`), runs `radar-ogm baselines` on it (with `--compare` against
the previous seed's dataset when it is still there, for the profile correlation) and checks
each target of the simulator-realism issue on the report:

- `prior<=cfar`: on the test scene the no-radar prior is no better than `cfar-ism`, on MAE
  (prior MAE >= cfar-ism's) and on mIoU (prior mIoU <= cfar-ism's);
- `prior>=12`: the prior's MAE on the test scene is at least 12 m;
- `prior>=8`: the prior's MAE is at least 8 m on every scene;
- `cfar-range`: `cfar-ism` on the test scene inside the thesis' range, mIoU 0.48-0.60 and MAE
  12-17 m;
- `loso-shape`: the open-road scene (1) is the hardest and the urban canyon (3) the easiest
  by MAE, for `cfar-ism` and for `prior-loso` (the prior fitted on the six other scenes);
- `profile-corr` (only for a seed compared with its predecessor): the mean over scenes of
  the per-column first-return profile correlation between the two seeds is at most 0.5.

Prints one line per seed and the pass counts, and writes `summary.json` and `summary.md`
into the work folder. A seed's dataset (about 2 GB) is deleted once the next seed has been
compared with it, unless `--keep-data`; reports are kept, and `--reuse` skips seeds whose
report is already there. Only the standard library is needed:

    python3 scripts/world_sweep.py --seeds 0-7 [--work out/world_sweep] [--frames 100]
    python3 scripts/world_sweep.py --summarize out/world_sweep/b*.json

To try a change to some presets quickly, keep one sweep's datasets (`--keep-data`) and simulate
only the changed scenes, linking the rest from it (a scene's world depends only on its preset
and the seed, so the linked scenes are what a full run would write):

    python3 scripts/world_sweep.py --seeds 0-7 --work out/base --keep-data
    python3 scripts/world_sweep.py --seeds 0-7 --work out/variant --only 3,5 --base 'out/base/s{seed}'
"""
from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

TEST_SCENE = 6
OPEN_ROAD = 1
URBAN = 3
TARGETS = ("prior<=cfar", "prior>=12", "prior>=8", "cfar-range", "loso-shape")


class ReportError(ValueError):
    """A baselines report that lacks a scene or method the targets need."""


def methods_by_scene(report: list[dict]) -> dict[int, dict[str, dict]]:
    """`{scene: {method: row}}` from a `radar-ogm baselines --json` report."""
    out: dict[int, dict[str, dict]] = {}
    for entry in report:
        try:
            out[int(entry["scene"])] = {m["method"]: m for m in entry["methods"]}
        except (KeyError, TypeError) as e:
            raise ReportError(f"report entry without scene/methods: {entry!r:.80}") from e
    for scene in (OPEN_ROAD, URBAN, TEST_SCENE):
        if scene not in out:
            raise ReportError(f"report has no scene {scene} (scenes {sorted(out)})")
        for method in ("prior", "prior-loso", "cfar-ism"):
            if method not in out[scene]:
                raise ReportError(f"scene {scene} has no method '{method}' (run baselines without --no-cfar)")
    return out


def check(report: list[dict]) -> dict:
    """Every target of the issue on one seed's report: `{"pass": {target: bool}, "fails": [..], ...}`."""
    m = methods_by_scene(report)
    prior, cfar = m[TEST_SCENE]["prior"], m[TEST_SCENE]["cfar-ism"]
    fails: list[str] = []
    ok: dict[str, bool] = {}
    ok["prior<=cfar"] = prior["mae_m"] >= cfar["mae_m"] and prior["miou"] <= cfar["miou"]
    if not ok["prior<=cfar"]:
        fails.append(f"prior {prior['mae_m']:.2f} m / {prior['miou']:.3f} vs cfar-ism {cfar['mae_m']:.2f} / {cfar['miou']:.3f}")
    ok["prior>=12"] = prior["mae_m"] >= 12.0
    if not ok["prior>=12"]:
        fails.append(f"prior {prior['mae_m']:.2f} m < 12 on the test scene")
    worst = min(m, key=lambda s: m[s]["prior"]["mae_m"])
    ok["prior>=8"] = m[worst]["prior"]["mae_m"] >= 8.0
    if not ok["prior>=8"]:
        fails.append(f"prior {m[worst]['prior']['mae_m']:.2f} m < 8 on scene {worst}")
    ok["cfar-range"] = 12.0 <= cfar["mae_m"] <= 17.0 and 0.48 <= cfar["miou"] <= 0.60
    if not ok["cfar-range"]:
        fails.append(f"cfar-ism {cfar['mae_m']:.2f} m / {cfar['miou']:.3f} outside 12-17 m / 0.48-0.60")
    shape = True
    for method in ("cfar-ism", "prior-loso"):
        maes = {s: m[s][method]["mae_m"] for s in m if method in m[s]}
        hardest, easiest = max(maes, key=maes.get), min(maes, key=maes.get)
        if hardest != OPEN_ROAD:
            shape = False
            fails.append(f"{method}: hardest scene {hardest} ({maes[hardest]:.2f} m; open road {maes[OPEN_ROAD]:.2f})")
        if easiest != URBAN:
            shape = False
            fails.append(f"{method}: easiest scene {easiest} ({maes[easiest]:.2f} m; urban {maes[URBAN]:.2f})")
    ok["loso-shape"] = shape
    corr = [e.get("profile_correlation") for e in report if e.get("profile_correlation") is not None]
    if corr:
        mean_corr = sum(corr) / len(corr)
        ok["profile-corr"] = mean_corr <= 0.5
        if not ok["profile-corr"]:
            fails.append(f"mean profile correlation {mean_corr:.2f} > 0.5")
    else:
        mean_corr = None
    per_scene = {
        s: {k: (m[s][k]["mae_m"], m[s][k]["miou"]) for k in ("prior", "prior-loso", "cfar-ism") if k in m[s]}
        for s in sorted(m)
    }
    return {"pass": ok, "all": all(ok.values()), "fails": fails, "mean_profile_corr": mean_corr, "scenes": per_scene}


def parse_seeds(text: str) -> list[int]:
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part:
            a, b = part.split("-", 1)
            seeds.extend(range(int(a), int(b) + 1))
        else:
            seeds.append(int(part))
    if not seeds:
        raise argparse.ArgumentTypeError(f"no seeds in '{text}'")
    return seeds


def line(seed: str, res: dict) -> str:
    sc = res["scenes"]
    row = " ".join(f"{s}:{v['cfar-ism'][0]:4.1f}/{v['prior-loso'][0]:4.1f}" for s, v in sc.items())
    return f"seed {seed:>4}  cfar-ism/prior-loso MAE per scene {row}  {'OK' if res['all'] else '; '.join(res['fails'])}"


def summarize(results: dict[str, dict], out: Path | None) -> None:
    n = len(results)
    counts = {t: sum(r["pass"].get(t, False) for r in results.values()) for t in TARGETS}
    corr_n = sum("profile-corr" in r["pass"] for r in results.values())
    corr_ok = sum(r["pass"].get("profile-corr", False) for r in results.values())
    every = [s for s, r in results.items() if r["all"]]
    print(f"\n{n} seeds; every target on {len(every)}: {', '.join(every) or 'none'}")
    for t in TARGETS:
        print(f"  {t:12s} {counts[t]}/{n}")
    if corr_n:
        print(f"  {'profile-corr':12s} {corr_ok}/{corr_n} compared pairs")
    if out is None:
        return
    (out / "summary.json").write_text(json.dumps(results, indent=1))
    cols = TARGETS + (("profile-corr",) if corr_n else ())

    def cell(r: dict, t: str) -> str:
        if t not in r["pass"]:
            return "–"  # not compared with a neighbouring seed
        return "yes" if r["pass"][t] else "**no**"

    md = ["| seed | " + " | ".join(cols) + " | all | what fails |", "|---|" + "---|" * (len(cols) + 2)]
    for s, r in results.items():
        cells = " | ".join(cell(r, t) for t in cols)
        md.append(f"| {s} | {cells} | {'yes' if r['all'] else '**no**'} | {'; '.join(r['fails'])} |")
    totals = [f"{counts[t]}/{n}" for t in TARGETS] + ([f"{corr_ok}/{corr_n}"] if corr_n else [])
    md.append(f"| **{len(every)}/{n}** | " + " | ".join(totals) + " | | |")
    (out / "summary.md").write_text("\n".join(md) + "\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=parse_seeds, default=parse_seeds("0-7"), help="e.g. 0-15 or 0,1,2 (default 0-7)")
    ap.add_argument("--frames", type=int, default=100, help="frames per scene (the issue's size: 100)")
    ap.add_argument("--work", type=Path, default=Path("out/world_sweep"), help="datasets and reports go here")
    ap.add_argument("--binary", type=Path, default=Path("target/release/radar-ogm"))
    ap.add_argument("--config", type=Path, default=Path("training/sim_data.json"))
    ap.add_argument("--keep-data", action="store_true", help="keep every seed's dataset (about 2 GB each)")
    ap.add_argument("--reuse", action="store_true", help="skip seeds whose report b<seed>.json exists")
    ap.add_argument("--summarize", nargs="+", type=Path, metavar="REPORT", help="only check these reports")
    ap.add_argument("--only", type=parse_seeds, metavar="SCENES", help="simulate only these scenes (e.g. 3,5); needs --base")
    ap.add_argument("--base", metavar="PATTERN", help="where the other scenes are linked from, with {seed} (e.g. 'out/base/s{seed}')")
    a = ap.parse_args(argv)
    if (a.only is None) != (a.base is None):
        ap.error("--only and --base go together")
    if a.only is not None and not all(1 <= k <= 7 for k in a.only):
        ap.error(f"--only: scenes are 1..7, got {a.only}")

    if a.summarize:
        results = {}
        for p in a.summarize:
            try:
                results[p.stem] = check(json.loads(p.read_text()))
            except (OSError, json.JSONDecodeError, ReportError) as e:
                print(f"error: {p}: {e}", file=sys.stderr)
                return 1
            print(line(p.stem, results[p.stem]))
        summarize(results, None)
        return 0

    if not a.binary.is_file():
        print(f"error: no CLI binary at {a.binary} (cargo build --release -p radar-ogm-cli)", file=sys.stderr)
        return 1
    a.work.mkdir(parents=True, exist_ok=True)
    results: dict[str, dict] = {}
    prev: Path | None = None
    for seed in a.seeds:
        report_path = a.work / f"b{seed}.json"
        data = a.work / f"s{seed}"
        if not (a.reuse and report_path.is_file()):
            t0 = time.time()
            if data.exists():
                shutil.rmtree(data)
            sim = [str(a.binary), "simulate", "--geometry", "compact", "--scenes", "7", "--frames", str(a.frames),
                   "--seed", str(seed), "--config", str(a.config), "--out", str(data)]
            links = []
            if a.only is not None:
                sim += ["--only", ",".join(map(str, a.only))]
                src = Path(a.base.format(seed=seed))
                links = [(data / f"scene_{k}", src / f"scene_{k}") for k in range(1, 8) if k not in a.only]
                missing = [str(t) for _, t in links if not t.is_dir()]
                if missing:
                    print(f"error: seed {seed}: --base lacks {', '.join(missing)}", file=sys.stderr)
                    return 1
            base = [str(a.binary), "baselines", "--data", str(data), "--json", str(report_path)]
            if prev is not None and prev.exists():
                base += ["--compare", str(prev)]
            for cmd in (sim, base):
                r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                if r.returncode != 0:
                    print(f"error: seed {seed}: {' '.join(cmd[:2])} failed:\n{r.stderr[-2000:]}", file=sys.stderr)
                    return 1
                if cmd is sim:
                    for link, target in links:
                        link.symlink_to(target.resolve(), target_is_directory=True)
            if prev is not None and prev.exists() and not a.keep_data:
                shutil.rmtree(prev)
            prev = data
            print(f"# seed {seed}: simulated and scored in {time.time() - t0:.0f} s", file=sys.stderr)
        try:
            results[str(seed)] = check(json.loads(report_path.read_text()))
        except (OSError, json.JSONDecodeError, ReportError) as e:
            print(f"error: {report_path}: {e}", file=sys.stderr)
            return 1
        print(line(str(seed), results[str(seed)]), flush=True)
    if prev is not None and prev.exists() and not a.keep_data:
        shutil.rmtree(prev)
    summarize(results, a.work)
    return 0


if __name__ == "__main__":
    sys.exit(main())
