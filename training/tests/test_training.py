import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from radar_ogm_train.data import write_synthetic_scene
from radar_ogm_train.train import Trainer, load_config

PKG = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    from radar_ogm_train.geometry import Geometry

    g = Geometry.tiny(16, 8, 16)
    root = tmp_path_factory.mktemp("data")
    for n in range(1, 8):
        write_synthetic_scene(root / f"scene_{n}", g, 8, seed=n, number=n, dtype=np.float16 if n % 2 else np.float32)
    return root


def tiny_cfg(**kw):
    cfg = load_config(None, {"name": "t", "batch_size": 4, "epochs": 1, "steps_per_epoch": 20, "threads": 1,
                             "optimizer": {"kind": "adam", "lr": 1e-2, "weight_decay": 0.0}})
    cfg["model"] = {"kind": "first_return", "encoder": "dse", "widths": [4, 8]}
    cfg.update(kw)
    return cfg


def test_twenty_steps_lower_the_loss(dataset, tmp_path):
    tr = Trainer(tiny_cfg(), dataset, tmp_path, quiet=True)
    fixed = next(iter(torch.utils.data.DataLoader(tr.train_set, batch_size=8, shuffle=False,
                                                  collate_fn=__import__("radar_ogm_train.train").train.collate)))

    def loss_on_fixed():
        tr.model.eval()
        with torch.no_grad():
            return float(tr.loss_of(tr.model(fixed["cube"]), fixed))

    before = loss_on_fixed()
    tr.fit()
    after = loss_on_fixed()
    assert after < 0.7 * before, (before, after)
    log = [json.loads(l) for l in (tmp_path / "log.jsonl").read_text().splitlines()]
    assert log[0]["epoch"] == 0 and "val_miou" in log[0] and (tmp_path / "curves.png").stat().st_size > 1000


def test_a_fresh_run_in_a_used_folder_starts_its_own_log(dataset, tmp_path):
    cfg = tiny_cfg(epochs=2, steps_per_epoch=2)
    Trainer(cfg, dataset, tmp_path, quiet=True).fit()
    Trainer(cfg, dataset, tmp_path, quiet=True).fit()
    epochs = [json.loads(l)["epoch"] for l in (tmp_path / "log.jsonl").read_text().splitlines()]
    assert epochs == [0, 1], epochs
    resumed = Trainer(dict(cfg, epochs=3), dataset, tmp_path, quiet=True)
    assert resumed.resume()
    resumed.fit()
    epochs = [json.loads(l)["epoch"] for l in (tmp_path / "log.jsonl").read_text().splitlines()]
    assert epochs == [0, 1, 2], epochs


def test_loso_fold_selects_the_split(dataset, tmp_path):
    tr = Trainer(tiny_cfg(loso_fold=5), dataset, tmp_path, quiet=True)
    assert tr.split == {"train": [1, 2, 3, 4, 5], "val": [7], "test": [6]}
    assert sorted(tr.train_set.scenes) == [1, 2, 3, 4, 5] and list(tr.val_set.scenes) == [7]


def test_checkpoint_resume_continues_identically(dataset, tmp_path):
    cfg = tiny_cfg(epochs=2, steps_per_epoch=3, mirror_p=0.0)
    a = Trainer(cfg, dataset, tmp_path / "a", quiet=True)
    a.fit()
    b1 = Trainer(dict(cfg, epochs=1), dataset, tmp_path / "b", quiet=True)
    b1.fit()
    b2 = Trainer(cfg, dataset, tmp_path / "b", quiet=True)
    assert b2.resume() and b2.epoch == 1
    b2.fit()
    for (k, va), vb in zip(a.model.state_dict().items(), b2.model.state_dict().values()):
        assert torch.allclose(va.float(), vb.float(), atol=1e-6), k


def test_weight_ema_follows_its_rule():
    from radar_ogm_train.train import WeightEma

    net = torch.nn.Sequential(torch.nn.Linear(3, 2), torch.nn.BatchNorm1d(2))
    ema = WeightEma(net, 0.9)
    start = {k: v.clone() for k, v in net.state_dict().items()}
    with torch.no_grad():
        for p in net.parameters():
            p.add_(1.0)
    net.train()
    net(torch.randn(5, 3))  # moves the batch-norm statistics and its integer counter
    ema.update(net)
    now = net.state_dict()
    for k, v in ema.model.state_dict().items():
        if v.is_floating_point():
            assert torch.allclose(v, 0.9 * start[k] + 0.1 * now[k], atol=1e-6), k
        else:
            assert torch.equal(v, now[k]), k
    assert all(not p.requires_grad for p in ema.model.parameters())
    for bad in (0.0, 1.0, 1.5):
        with pytest.raises(ValueError, match="ema_decay"):
            WeightEma(net, bad)


def test_optimizer_groups_train_prefixed_parameters_at_their_own_rate(dataset, tmp_path):
    opt = {"kind": "adam", "lr": 1e-3, "weight_decay": 0.0,
           "groups": [{"prefix": "front.", "lr": 1e-2}, {"prefix": "backbone.unet.enc.0.", "lr": 0.0}]}
    cfg = tiny_cfg(epochs=1, steps_per_epoch=3, optimizer=opt)
    tr = Trainer(cfg, dataset, tmp_path / "a", quiet=True)
    names = {id(p): n for n, p in tr.model.named_parameters()}
    groups = [(g["lr"], {names[id(p)] for p in g["params"]}) for g in tr.opt.param_groups]
    assert [lr for lr, _ in groups] == [1e-3, 1e-2, 0.0]
    assert all(n.startswith("front.") for n in groups[1][1]) and groups[1][1]
    assert all(n.startswith("backbone.unet.enc.0.") for n in groups[2][1]) and groups[2][1]
    assert not any(n.startswith(("front.", "backbone.unet.enc.0.")) for n in groups[0][1])
    assert sum(len(s) for _, s in groups) == len(names)
    frozen = {n: p.detach().clone() for n, p in tr.model.named_parameters() if n in groups[2][1]}
    moved = {n: p.detach().clone() for n, p in tr.model.named_parameters() if n in groups[0][1]}
    tr.fit()
    now = dict(tr.model.named_parameters())
    # a zero rate leaves its group where it was; the base group trains
    assert all(torch.equal(now[n].detach(), v) for n, v in frozen.items())
    assert any(not torch.equal(now[n].detach(), v) for n, v in moved.items())
    # a prefix that matches nothing is refused, and so is a malformed group
    for bad in ([{"prefix": "frontend.", "lr": 1e-2}], [{"prefix": "front."}]):
        with pytest.raises(SystemExit, match=r"optimizer\.groups\[0\]"):
            Trainer(tiny_cfg(optimizer=dict(opt, groups=bad)), dataset, tmp_path / "b", quiet=True)


def test_ema_run_validates_and_checkpoints_the_average_and_resumes_identically(dataset, tmp_path):
    cfg = tiny_cfg(epochs=2, steps_per_epoch=3, mirror_p=0.0, ema_decay=0.5)
    a = Trainer(cfg, dataset, tmp_path / "a", quiet=True)
    a.fit()
    last = torch.load(tmp_path / "a" / "last.pt", weights_only=False)
    for k, v in a.model.state_dict().items():
        assert torch.equal(last["model"][k], v), k
        assert torch.equal(last["ema"]["model"][k], a.ema.model.state_dict()[k]), k
    assert last["ema"]["steps"] == 6
    # the average differs from the trained weights, and validation scored the average
    assert any(not torch.equal(v, a.model.state_dict()[k]) for k, v in a.ema.model.state_dict().items()
               if v.is_floating_point())
    assert a.history[-1]["val_loss"] == pytest.approx(a.evaluate(a.val_set)["loss"], rel=1e-6)
    best = torch.load(tmp_path / "a" / "best.pt", weights_only=False)
    assert "ema" not in best
    if a.history[-1]["best"]:
        for k, v in a.ema.model.state_dict().items():
            assert torch.equal(best["model"][k], v), k
    # resuming restores the trained weights and their average
    b1 = Trainer(dict(cfg, epochs=1), dataset, tmp_path / "b", quiet=True)
    b1.fit()
    b2 = Trainer(cfg, dataset, tmp_path / "b", quiet=True)
    assert b2.resume() and b2.epoch == 1
    b2.fit()
    for net_a, net_b in ((a.model, b2.model), (a.ema.model, b2.ema.model)):
        for (k, va), vb in zip(net_a.state_dict().items(), net_b.state_dict().values()):
            assert torch.allclose(va.float(), vb.float(), atol=1e-6), k
    # the final evaluation runs the best checkpoint's weights
    b2.load_best()
    for k, v in torch.load(tmp_path / "b" / "best.pt", weights_only=False)["model"].items():
        assert torch.equal(b2.ema.model.state_dict()[k], v), k
    # a checkpoint without an average cannot resume an averaged run
    c = Trainer(dict(cfg, ema_decay=None, epochs=1), dataset, tmp_path / "c", quiet=True)
    c.fit()
    with pytest.raises(SystemExit, match="ema_decay"):
        Trainer(cfg, dataset, tmp_path / "c", quiet=True).resume()


@pytest.mark.parametrize("kind", ["polarnet", "temporal"])
def test_other_models_train(dataset, tmp_path, kind):
    if kind == "polarnet":
        cfg = tiny_cfg(steps_per_epoch=3)
        cfg["model"] = {"kind": "polarnet", "widths": [4, 8]}
        cfg["optimizer"] = None  # the PolarNet default: AdamW 1e-3, weight decay 1e-4
        tr = Trainer(cfg, dataset, tmp_path, quiet=True)
        assert isinstance(tr.opt, torch.optim.AdamW) and tr.monitor == "val_miou"
        assert tr.opt.param_groups[0]["lr"] == 1e-3 and tr.opt.param_groups[0]["weight_decay"] == 1e-4
        tr.fit()
        return
    single = Trainer(tiny_cfg(steps_per_epoch=2), dataset, tmp_path / "single", quiet=True)
    single.fit()
    cfg = tiny_cfg(steps_per_epoch=3, init_from=str(tmp_path / "single" / "best.pt"))
    cfg["model"] = {"kind": "temporal", "encoder": "dse", "widths": [4, 8], "frames": 3}
    tr = Trainer(cfg, dataset, tmp_path / "temporal", quiet=True)
    frozen = {k: v.clone() for k, v in tr.model.state_dict().items() if not k.startswith("fusion")}
    trainable = [n for n, p in tr.model.named_parameters() if p.requires_grad]
    assert trainable and all(n.startswith("fusion") for n in trainable)
    tr.fit()
    for k, v in tr.model.state_dict().items():
        if k in frozen:
            assert torch.equal(v, frozen[k]), f"{k} changed although frozen"


def test_temporal_config_must_restate_the_single_frame_architecture(dataset, tmp_path):
    """A hazard-head single-frame checkpoint: a temporal config that restates it trains; one that
    names another head is refused with an error naming the key (evaluation and export rebuild the
    temporal model from its config, so a mismatch would load the wrong graph later)."""
    single_cfg = tiny_cfg(steps_per_epoch=2)
    single_cfg["model"]["head"] = "hazard"
    Trainer(single_cfg, dataset, tmp_path / "single", quiet=True).fit()
    cfg = tiny_cfg(steps_per_epoch=2, init_from=str(tmp_path / "single" / "best.pt"))
    cfg["model"] = {"kind": "temporal", "encoder": "dse", "widths": [4, 8], "frames": 3, "head": "hazard"}
    tr = Trainer(cfg, dataset, tmp_path / "temporal", quiet=True)
    assert tr.model.backbone.head.kind == "hazard"
    tr.fit()
    cfg["model"]["head"] = "softmax"
    with pytest.raises(ValueError, match="model.head"):
        Trainer(cfg, dataset, tmp_path / "temporal2", quiet=True)


def test_torchrun_gloo_two_ranks_agree(dataset, tmp_path):
    cfg = tiny_cfg(steps_per_epoch=2, epochs=1)
    (tmp_path / "cfg.json").write_text(json.dumps(cfg))
    script = tmp_path / "ddp_check.py"
    script.write_text(
        "import sys, torch, torch.distributed as dist\n"
        "from radar_ogm_train.train import Trainer, load_config, setup_distributed\n"
        "setup_distributed('cpu')\n"
        f"tr = Trainer(load_config({str(tmp_path / 'cfg.json')!r}), {str(dataset)!r}, {str(tmp_path / 'out')!r}, quiet=True)\n"
        "tr.fit()\n"
        "v = torch.nn.utils.parameters_to_vector(tr.model.parameters()).detach()\n"
        "torch.save(v, sys.argv[1] + f'/params_{dist.get_rank()}.pt')\n"
        "dist.destroy_process_group()\n")
    env = dict(os.environ, PYTHONPATH=str(PKG), OMP_NUM_THREADS="1")
    import socket

    with socket.socket() as sock:  # a free local port for the rendezvous
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    r = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2", "--master_addr",
                        "127.0.0.1", "--master_port", str(port), str(script), str(tmp_path)], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    p0, p1 = torch.load(tmp_path / "params_0.pt"), torch.load(tmp_path / "params_1.pt")
    init = Trainer(cfg, dataset, tmp_path / "init", quiet=True)
    v0 = torch.nn.utils.parameters_to_vector(init.model.parameters()).detach()
    assert torch.equal(p0, p1), "both ranks hold the same parameters after the steps"
    assert not torch.allclose(p0, v0), "the steps changed the parameters"


def test_evaluate_reports_model_shuffled_and_prior(dataset, tmp_path):
    from radar_ogm_train import evaluate
    from radar_ogm_train.data import Scene, find_scenes

    tr = Trainer(tiny_cfg(steps_per_epoch=2), dataset, tmp_path, quiet=True)
    tr.fit()
    assert evaluate.main(["--checkpoint", str(tmp_path / "best.pt"), "--data", str(dataset), "--out",
                          str(tmp_path / "eval.json")]) == 0
    rows = json.loads((tmp_path / "eval.json").read_text())["rows"]
    assert set(rows) == {"model", "shuffled_input", "prior"} and all(r["frames"] == 8 for r in rows.values())
    train = [Scene(p) for n, p in find_scenes(dataset).items() if n in (1, 3, 4, 5, 7)]
    prior = evaluate.column_prior(train)
    t = np.concatenate([s.first_return for s in train])
    for a in range(t.shape[1]):  # the prior minimises the training MAE of its column
        costs = [np.abs(t[:, a] - k).sum() for k in range(17)]
        assert costs[prior[a]] == min(costs)


def test_init_from_a_doppler_max_checkpoint_warm_starts_the_full_cube_model(dataset, tmp_path):
    """`init_from` on a single-frame config: a Doppler-max checkpoint warm-starts a `dse_maxskip`
    model (`maxskip_norm: "own"`), which then computes exactly the source model's output; a
    checkpoint of the same architecture is loaded as it is; other pairs are refused."""
    src_cfg = tiny_cfg(steps_per_epoch=2)
    src_cfg["model"] = {"kind": "first_return", "encoder": "doppler_max", "widths": [4, 8]}
    src = Trainer(src_cfg, dataset, tmp_path / "dmax", quiet=True)
    src.fit()
    ck = str(tmp_path / "dmax" / "best.pt")
    src.load_best()
    cfg = tiny_cfg(steps_per_epoch=2, init_from=ck)
    cfg["model"] = {"kind": "first_return", "encoder": "dse_maxskip", "widths": [4, 8], "maxskip_norm": "own"}
    tr = Trainer(cfg, dataset, tmp_path / "cube", quiet=True)
    x = torch.stack([tr.train_set[i]["cube"] for i in range(3)])
    src.model.eval(), tr.model.eval()
    with torch.no_grad():
        assert torch.allclose(tr.model(x), src.model(x), atol=1e-5)
    tr.fit()
    same = Trainer(dict(src_cfg, init_from=ck), dataset, tmp_path / "again", quiet=True)
    same.model.eval()
    with torch.no_grad():
        assert torch.equal(same.model(x), src.model(x)), "same architecture: the checkpoint as it is"
    bad = tiny_cfg(steps_per_epoch=2, init_from=ck)  # a plain DSE cannot take a Doppler-max backbone
    with pytest.raises(ValueError, match="maxskip_norm `own`"):
        Trainer(bad, dataset, tmp_path / "bad", quiet=True)


def test_evaluate_loads_every_model_kind_from_its_checkpoint(tmp_path):
    """`evaluate.load_model` rebuilds a checkpoint's model from its config, including a temporal
    model whose `dse_maxskip` skip has its own normalisation (`maxskip_norm: "own"`)."""
    from radar_ogm_train.evaluate import load_model
    from radar_ogm_train.geometry import Geometry
    from radar_ogm_train.models import build_model

    g = Geometry.tiny(16, 8, 16)
    for mc in ({"kind": "temporal", "encoder": "dse_maxskip", "widths": [4, 8], "maxskip_norm": "own", "frames": 3},
               {"kind": "first_return", "encoder": "dse_maxskip", "widths": [4, 8], "maxskip_norm": "own"},
               {"kind": "polarnet", "widths": [4, 8]}):
        torch.manual_seed(0)
        m = build_model(mc, g).eval()
        path = tmp_path / f"{mc['kind']}.pt"
        torch.save({"config": {"model": mc}, "model": m.state_dict()}, path)
        back = load_model(str(path), g)
        x = torch.rand(2, 3, g.doppler_bins, g.range_bins, g.azimuth_bins) if mc["kind"] == "temporal" else (
            torch.rand(2, 1, g.range_bins, g.azimuth_bins) if mc["kind"] == "polarnet"
            else torch.rand(2, g.doppler_bins, g.range_bins, g.azimuth_bins))
        with torch.no_grad():
            assert torch.equal(back(x), m(x)), mc["kind"]


@pytest.mark.parametrize("mc", [
    {"kind": "first_return", "encoder": "dse_maxskip", "widths": [4, 8], "maxskip_norm": "own"},
    {"kind": "polarnet", "widths": [4, 8]},
    {"kind": "temporal", "encoder": "dse_maxskip", "widths": [4, 8], "maxskip_norm": "own", "frames": 3},
], ids=["first_return", "polarnet", "temporal"])
def test_evaluate_scores_an_onnx_graph_as_its_checkpoint(dataset, tmp_path, mc):
    """`evaluate --onnx` (a shipped graph, no checkpoint) gives the checkpoint's table: the same
    frames, and metrics equal to float tolerance, for every exported kind (the temporal model
    as its encoder and fusion head)."""
    from radar_ogm_train import evaluate
    from radar_ogm_train.export import export_trained
    from radar_ogm_train.geometry import Geometry
    from radar_ogm_train.models import build_model

    g = Geometry.tiny(16, 8, 16)
    torch.manual_seed(3)
    m = build_model(mc, g).eval()
    # Non-trivial normalisation statistics, so that the graph's own normalisation is exercised.
    for name, buf in m.named_buffers():
        if name.endswith("mean"):
            buf.fill_(0.1)
        elif name.endswith("std"):
            buf.fill_(0.7)
    split = {"train": [1, 3, 4, 5, 7], "val": [2], "test": [6]}
    ck = tmp_path / "best.pt"
    torch.save({"config": {"model": mc}, "model": m.state_dict(), "split": split}, ck)
    paths = export_trained(m, tmp_path, "m", g, {})
    assert evaluate.main(["--checkpoint", str(ck), "--data", str(dataset), "--out", str(tmp_path / "ck.json")]) == 0
    onnx_args = ["--onnx", str(paths[0])] + (["--onnx-head", str(paths[1])] if len(paths) == 2 else [])
    assert evaluate.main(onnx_args + ["--data", str(dataset), "--out", str(tmp_path / "onnx.json")]) == 0
    a = json.loads((tmp_path / "ck.json").read_text())
    b = json.loads((tmp_path / "onnx.json").read_text())
    assert b["split"] == split and b["onnx"] == str(paths[0])
    for row in ("model", "shuffled_input", "prior"):
        assert a["rows"][row]["frames"] == b["rows"][row]["frames"] == (6 if mc["kind"] == "temporal" else 8)
        for k in ("iou_free", "iou_unfree", "miou", "mae_m"):
            assert abs(a["rows"][row][k] - b["rows"][row][k]) < 1e-6, (row, k, a["rows"][row][k], b["rows"][row][k])


def test_evaluate_refuses_an_encoder_without_its_head(dataset, tmp_path):
    from radar_ogm_train import evaluate
    from radar_ogm_train.export import export_trained
    from radar_ogm_train.geometry import Geometry
    from radar_ogm_train.models import build_model

    g = Geometry.tiny(16, 8, 16)
    m = build_model({"kind": "temporal", "encoder": "dse", "widths": [4, 8], "frames": 3}, g).eval()
    enc, head = export_trained(m, tmp_path, "t", g, {})
    for args in (["--onnx", str(enc)], ["--onnx", str(head)], ["--onnx", str(head), "--onnx-head", str(enc)]):
        with pytest.raises(SystemExit) as e:
            evaluate.main(args + ["--data", str(dataset)])
        assert e.value.code == 2, args


def test_ensemble_averages_member_distributions_and_round_trips(dataset, tmp_path):
    """`radar_ogm_train.ensemble`: two members trained separately (the second warm-started from
    a Doppler-max stage) become one model whose output is the log of the mean of the members'
    (mirror-averaged) distributions; its checkpoint reloads through `evaluate.load_model`, its
    card sums every stage's training time, its ONNX graph equals PyTorch to 1e-4; members of
    another kind or trained on another split are refused, naming the member."""
    from radar_ogm_train import ensemble
    from radar_ogm_train.evaluate import load_model
    from radar_ogm_train.export import check_parity, read_metadata
    from radar_ogm_train.models import FirstReturnEnsemble

    a_cfg = tiny_cfg(steps_per_epoch=2)
    a_cfg["model"] = {"kind": "first_return", "encoder": "dse", "widths": [4, 8]}
    a = Trainer(a_cfg, dataset, tmp_path / "a", quiet=True)
    a.fit()
    d_cfg = tiny_cfg(steps_per_epoch=2, seed=1)
    d_cfg["model"] = {"kind": "first_return", "encoder": "doppler_max", "widths": [4, 8]}
    Trainer(d_cfg, dataset, tmp_path / "d", quiet=True).fit()
    b_cfg = tiny_cfg(steps_per_epoch=2, seed=1, init_from=str(tmp_path / "d" / "best.pt"))
    b_cfg["model"] = {"kind": "first_return", "encoder": "dse_maxskip", "widths": [4, 8], "maxskip_norm": "own"}
    Trainer(b_cfg, dataset, tmp_path / "b", quiet=True).fit()
    members = [str(tmp_path / "a" / "best.pt"), str(tmp_path / "b" / "best.pt")]
    out = tmp_path / "ens"
    args = ["--data", str(dataset), "--out", str(out), "--export-dir", str(tmp_path / "models"), "--export-name", "fr"]
    assert ensemble.main([x for m in members for x in ("--member", m)] + ["--mirror-average"] + args) == 0

    g = a.geometry
    model = load_model(str(out / "best.pt"), g)
    assert isinstance(model, FirstReturnEnsemble) and model.mirror_average
    x = torch.stack([a.train_set[i]["cube"] for i in range(3)])
    singles = []
    for p in members:
        m = load_model(p, g)
        m.mirror = __import__("radar_ogm_train.models").models.MirrorAverage(g)
        with torch.no_grad():
            singles.append(torch.softmax(m(x), -1))
    with torch.no_grad():
        got = model(x)
    want = torch.log((singles[0] + singles[1]) / 2)
    assert torch.allclose(got, want, atol=1e-5)
    assert torch.allclose(got.exp().sum(-1), torch.ones(got.shape[:-1]), atol=1e-5)
    assert not torch.allclose(singles[0], singles[1], atol=1e-3), "members must differ for the test to mean anything"

    card = json.loads((tmp_path / "models" / "fr.card.json").read_text())
    chains = card["training"]["members"]
    assert [len(c) for c in chains] == [1, 2], "member b's chain holds its Doppler-max stage"
    assert card["training"]["train_time_s"] == pytest.approx(sum(s["train_time_s"] for c in chains for s in c))
    assert card["training"]["train_time_s"] > 0
    assert read_metadata(tmp_path / "models" / "fr.onnx")["radar_ogm.kind"] == "first_return"
    assert check_parity(tmp_path / "models" / "fr.onnx") <= 1e-4
    result = json.loads((out / "result.json").read_text())
    assert 0.0 <= result["val"]["miou"] <= 1.0 and "test" in result

    # refusals: a PolarNet member; a member trained on another split
    p_cfg = tiny_cfg(steps_per_epoch=1)
    p_cfg["model"] = {"kind": "polarnet", "widths": [4, 8]}
    Trainer(p_cfg, dataset, tmp_path / "p", quiet=True).fit()
    with pytest.raises(SystemExit, match=r"member 1 .*polarnet"):
        ensemble.main(["--member", members[0], "--member", str(tmp_path / "p" / "best.pt"), "--no-export"] + args[:4])
    s_cfg = tiny_cfg(steps_per_epoch=1, split={"train": [1, 3], "val": [2], "test": [6]})
    Trainer(s_cfg, dataset, tmp_path / "s", quiet=True).fit()
    with pytest.raises(SystemExit, match=r"member 1 .*split"):
        ensemble.main(["--member", members[0], "--member", str(tmp_path / "s" / "best.pt"), "--no-export"] + args[:4])
