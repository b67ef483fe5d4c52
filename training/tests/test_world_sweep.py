"""scripts/world_sweep.py: the issue-11 target checks on a `radar-ogm baselines` report."""
import importlib.util
import json
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "world_sweep.py"
_spec = importlib.util.spec_from_file_location("world_sweep", _PATH)
ws = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ws)


def report(overrides=None, corr=None):
    """A 7-scene report where every target holds; `overrides[(scene, method)] = (mae, miou)`."""
    # cfar-ism / prior-loso MAE: open road hardest, urban easiest; test scene: cfar 13 m / 0.55,
    # prior 15 m / 0.50.
    base = {
        1: {"cfar-ism": (23.0, 0.34), "prior-loso": (22.0, 0.40), "prior": (19.0, 0.45)},
        2: {"cfar-ism": (17.0, 0.49), "prior-loso": (15.5, 0.53), "prior": (15.0, 0.53)},
        3: {"cfar-ism": (10.0, 0.65), "prior-loso": (11.0, 0.63), "prior": (9.0, 0.69)},
        4: {"cfar-ism": (14.6, 0.53), "prior-loso": (14.5, 0.55), "prior": (14.0, 0.55)},
        5: {"cfar-ism": (13.8, 0.57), "prior-loso": (13.0, 0.59), "prior": (12.0, 0.62)},
        6: {"cfar-ism": (13.0, 0.55), "prior-loso": (16.4, 0.50), "prior": (15.0, 0.50)},
        7: {"cfar-ism": (13.8, 0.54), "prior-loso": (13.6, 0.57), "prior": (13.0, 0.57)},
    }
    for (scene, method), v in (overrides or {}).items():
        base[scene][method] = v
    return [
        {
            "scene": s,
            "frames": 100,
            "methods": [{"method": k, "mae_m": v[0], "miou": v[1]} for k, v in rows.items()],
            "profile_correlation": None if corr is None else corr[s - 1],
        }
        for s, rows in base.items()
    ]


def test_a_report_that_meets_every_target_passes():
    res = ws.check(report())
    assert res["all"], res["fails"]
    assert set(res["pass"]) == set(ws.TARGETS)
    assert res["fails"] == []


@pytest.mark.parametrize(
    "overrides, target",
    [
        # The prior beats cfar-ism on mIoU only: still a failure of "no better on both".
        ({(6, "prior"): (15.0, 0.56)}, "prior<=cfar"),
        ({(6, "prior"): (12.5, 0.50)}, "prior<=cfar"),
        ({(6, "prior"): (11.9, 0.40), (6, "cfar-ism"): (11.8, 0.55)}, "prior>=12"),
        ({(5, "prior"): (7.9, 0.70)}, "prior>=8"),
        ({(6, "cfar-ism"): (11.9, 0.55)}, "cfar-range"),
        ({(6, "cfar-ism"): (13.0, 0.61)}, "cfar-range"),
        ({(6, "cfar-ism"): (13.0, 0.47), (6, "prior"): (15.0, 0.45)}, "cfar-range"),
        # The easiest scene for prior-loso is the mixed one; the hardest for cfar-ism suburban.
        ({(7, "prior-loso"): (10.9, 0.60)}, "loso-shape"),
        ({(2, "cfar-ism"): (23.1, 0.30)}, "loso-shape"),
        ({(6, "cfar-ism"): (9.9, 0.55)}, "loso-shape"),
    ],
)
def test_each_target_fails_on_its_own(overrides, target):
    res = ws.check(report(overrides))
    assert not res["all"]
    assert not res["pass"][target], res
    # A change aimed at one target fails that one target only, with two forced exceptions: a
    # cfar-ism MAE under urban's also makes the test scene cfar-ism's easiest, and a prior under
    # 12 m that is no better than cfar-ism needs cfar-ism under 12 m too.
    failed = {t for t, ok in res["pass"].items() if not ok}
    if overrides == {(6, "cfar-ism"): (9.9, 0.55)}:
        assert failed == {"cfar-range", "loso-shape"}
    elif target == "prior>=12":
        assert failed == {"prior>=12", "cfar-range"}
    else:
        assert failed == {target}
    assert res["fails"]


def test_profile_correlation_is_checked_when_the_report_has_it():
    assert ws.check(report(corr=[0.2, 0.4, 0.5, 0.1, 0.9, 0.3, 0.2]))["pass"]["profile-corr"]  # mean 0.371
    res = ws.check(report(corr=[0.9, 0.4, 0.5, 0.6, 0.9, 0.3, 0.2]))  # mean 0.543
    assert not res["pass"]["profile-corr"] and not res["all"]
    assert "profile-corr" not in ws.check(report())["pass"]


def test_a_report_without_cfar_is_refused_with_the_reason():
    r = report()
    for e in r:
        e["methods"] = [m for m in e["methods"] if m["method"] != "cfar-ism"]
    with pytest.raises(ws.ReportError, match="cfar-ism"):
        ws.check(r)
    with pytest.raises(ws.ReportError, match="no scene 6"):
        ws.check([e for e in report() if e["scene"] != 6])


def test_summarize_mode_reads_reports_and_seed_lists_parse(tmp_path, capsys):
    (tmp_path / "b0.json").write_text(json.dumps(report()))
    (tmp_path / "b1.json").write_text(json.dumps(report({(6, "cfar-ism"): (11.0, 0.55)})))
    assert ws.main(["--summarize", str(tmp_path / "b0.json"), str(tmp_path / "b1.json")]) == 0
    out = capsys.readouterr().out
    assert "every target on 1: b0" in out and "cfar-range   1/2" in out
    (tmp_path / "bad.json").write_text("[{}]")
    assert ws.main(["--summarize", str(tmp_path / "bad.json")]) == 1
    assert ws.parse_seeds("0-3,7") == [0, 1, 2, 3, 7]


FAKE_CLI = r'''
import json, sys
from pathlib import Path
args = sys.argv[1:]
def opt(name):
    return args[args.index(name) + 1] if name in args else None
if args[0] == "simulate":
    out, seed = Path(opt("--out")), int(opt("--seed"))
    only = [int(k) for k in opt("--only").split(",")] if opt("--only") else range(1, 8)
    for k in only:
        (out / f"scene_{k}").mkdir(parents=True)
        (out / f"scene_{k}" / "seed").write_text(str(seed))
elif args[0] == "baselines":
    data = Path(opt("--data"))
    seeds = {int((data / f"scene_{k}" / "seed").read_text()) for k in range(1, 8)}
    assert len(seeds) == 1, seeds
    seed = seeds.pop()
    report = json.loads((data.parent / "template.json").read_text())
    if seed == 1:  # seed 1: cfar-ism too good on the test scene
        for e in report:
            if e["scene"] == 6:
                for m in e["methods"]:
                    if m["method"] == "cfar-ism":
                        m["mae_m"] = 11.0
    for e in report:
        e["profile_correlation"] = 0.3 if opt("--compare") else None
    Path(opt("--json")).write_text(json.dumps(report))
else:
    sys.exit(2)
'''


def fake_cli(tmp_path):
    import os
    import sys

    exe = tmp_path / "radar-ogm"
    exe.write_text(f"#!{sys.executable}\n" + FAKE_CLI)
    exe.chmod(0o755)
    assert os.access(exe, os.X_OK)
    return exe


def test_sweep_simulates_scores_and_deletes_each_dataset_after_its_comparison(tmp_path, capsys):
    exe, work = fake_cli(tmp_path), tmp_path / "work"
    work.mkdir()
    (work / "template.json").write_text(json.dumps(report()))
    assert ws.main(["--seeds", "0-1", "--work", str(work), "--binary", str(exe)]) == 0
    out = capsys.readouterr().out
    assert "every target on 1: 0" in out and "profile-corr 1/1" in out
    assert (work / "b0.json").is_file() and (work / "b1.json").is_file()
    # Seed 0 was compared with nothing, seed 1 with seed 0; both datasets are gone.
    assert json.loads((work / "b0.json").read_text())[0]["profile_correlation"] is None
    assert json.loads((work / "b1.json").read_text())[0]["profile_correlation"] == 0.3
    assert not (work / "s0").exists() and not (work / "s1").exists()
    md = (work / "summary.md").read_text()
    assert "| 1 | yes | yes | yes | **no** | yes | yes | **no** |" in md, md


def test_sweep_of_a_variant_links_the_unchanged_scenes_from_a_base_sweep(tmp_path):
    exe, base, var = fake_cli(tmp_path), tmp_path / "base", tmp_path / "var"
    for d in (base, var):
        d.mkdir()
        (d / "template.json").write_text(json.dumps(report()))
    assert ws.main(["--seeds", "0,1", "--work", str(base), "--binary", str(exe), "--keep-data"]) == 0
    args = ["--seeds", "0,1", "--work", str(var), "--binary", str(exe), "--keep-data"]
    assert ws.main(args + ["--only", "3,6", "--base", str(base / "s{seed}")]) == 0
    for seed in (0, 1):
        d = var / f"s{seed}"
        for k in range(1, 8):
            linked = (d / f"scene_{k}").is_symlink()
            assert linked == (k not in (3, 6)), (seed, k)
        assert (d / "scene_1").resolve() == (base / f"s{seed}" / "scene_1").resolve()
    # A base without the scenes to link is refused before anything is simulated.
    assert ws.main(["--seeds", "2", "--work", str(var), "--binary", str(exe), "--only", "6", "--base", str(base / "s{seed}")]) == 1
    assert not (var / "s2" / "scene_6").exists()
