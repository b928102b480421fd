import os
import socket

import numpy as np
import pytest
import torch
import torch.multiprocessing as mp
from torch import nn

from motionduet_lite import train as T


def make_model():
    torch.manual_seed(0)
    return nn.Sequential(nn.Linear(4, 16), nn.Dropout(0.1), nn.ReLU(), nn.Linear(16, 1))


def data(step, n=8):
    g = torch.Generator().manual_seed(step)
    x = torch.randn(n, 4, generator=g)
    return x, x.sum(-1, keepdim=True)


def loss_fn(model, rank=0, world=1):
    def step_loss(step):
        x, y = data(step)
        x, y = x[rank::world], y[rank::world]        # this rank's share of the batch
        mse = ((model(x) - y) ** 2).mean()
        return {"loss": mse, "mse": mse.detach()}
    return step_loss


def test_loss_falls_and_checkpoint_files(tmp_path):
    model = make_model()
    hist = T.train(model, loss_fn(model), steps=150, lr=1e-2, ckpt_dir=tmp_path / "ck", save_every=50,
                   config={"what": "toy"}, progress=False)
    assert np.mean(hist["loss"][-10:]) < 0.2 * np.mean(hist["loss"][:10])
    for f in ("model.safetensors", "optimizer.safetensors", "state.json", "config.json", "losses.csv"):
        assert (tmp_path / "ck" / f).is_file()
    assert hist["mse"] == hist["loss"]


def test_resume_gives_the_same_losses_as_an_uninterrupted_run(tmp_path):
    full_model = make_model()
    full = T.train(full_model, loss_fn(full_model), steps=40, lr=1e-2, progress=False)
    # "interrupted" after 20 steps (a checkpoint at 20), then a fresh process resumes from disk
    m1 = make_model()
    T.train(m1, loss_fn(m1), steps=20, lr=1e-2, ckpt_dir=tmp_path / "ck", save_every=10, progress=False)
    m2 = make_model()
    resumed = T.train(m2, loss_fn(m2), steps=40, lr=1e-2, ckpt_dir=tmp_path / "ck", save_every=10, progress=False)
    np.testing.assert_allclose(resumed["loss"], full["loss"], rtol=1e-6, atol=1e-7)
    for a, b in zip(m2.parameters(), full_model.parameters()):
        torch.testing.assert_close(a, b)
    # a finished run returns at once with its history
    m3 = make_model()
    again = T.train(m3, loss_fn(m3), steps=40, lr=1e-2, ckpt_dir=tmp_path / "ck", progress=False)
    assert again["loss"] == resumed["loss"]


def test_weights_round_trip_bit_exact(tmp_path):
    m = make_model()
    T.save_weights(m, tmp_path / "w.safetensors")
    m2 = nn.Sequential(nn.Linear(4, 16), nn.Dropout(0.1), nn.ReLU(), nn.Linear(16, 1))
    T.load_weights(m2, tmp_path / "w.safetensors")
    for a, b in zip(m.state_dict().values(), m2.state_dict().values()):
        assert torch.equal(a, b)
    (tmp_path / "bad.safetensors").write_bytes(b"garbage")
    with pytest.raises(ValueError, match="not a readable safetensors"):
        T.load_weights(m2, tmp_path / "bad.safetensors")
    with pytest.raises(FileNotFoundError, match="no weights"):
        T.load_weights(m2, tmp_path / "missing.safetensors")


def test_nan_loss_is_reported():
    m = make_model()
    with pytest.raises(FloatingPointError, match="loss became nan"):
        T.train(m, lambda step: m(torch.full((2, 4), float("nan"))).mean(), steps=3, progress=False)


def _ddp_worker(rank, world, port, out):
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port), RANK=str(rank), WORLD_SIZE=str(world))
    torch.set_num_threads(1)
    T.init_distributed()
    model = nn.Sequential(nn.Linear(4, 16), nn.ReLU(), nn.Linear(16, 1))   # no dropout: ranks draw differently
    torch.manual_seed(0)
    for p in model.parameters():
        nn.init.normal_(p, std=0.3)
    r, w = T.rank_and_world()
    T.train(model, loss_fn(model, r, w), steps=15, lr=1e-2, progress=False)
    if rank == 0:
        torch.save({k: v.clone() for k, v in model.state_dict().items()}, out)
    T.finish_distributed()


def test_ddp_two_gloo_processes_match_a_single_process(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0)); port = s.getsockname()[1]
    out = tmp_path / "ddp.pt"
    mp.spawn(_ddp_worker, args=(2, port, str(out)), nprocs=2, join=True)
    single = nn.Sequential(nn.Linear(4, 16), nn.ReLU(), nn.Linear(16, 1))
    torch.manual_seed(0)
    for p in single.parameters():
        nn.init.normal_(p, std=0.3)
    T.train(single, loss_fn(single), steps=15, lr=1e-2, progress=False)
    ddp = torch.load(out)
    for k, v in single.state_dict().items():
        torch.testing.assert_close(ddp[k], v, rtol=1e-5, atol=1e-6)


def test_loss_slope_reads_the_last_fifth_of_training():
    from motionduet_lite.train import loss_slope
    steps = list(range(0, 10001, 10))
    falling = {"step": steps, "loss": [1.0 - 1e-5 * s for s in steps]}        # 1% of 1.0 per 1,000 steps
    out = loss_slope(falling)
    assert out["from_step"] == 8000 and out["to_step"] == 10000
    assert abs(out["slope_pct_per_1000"] - 100 * -0.01 / np.mean([1.0 - 1e-5 * s for s in steps if s >= 8000])) < 1e-6
    flat = {"step": steps, "loss": [0.5 if s > 5000 else None for s in steps]}
    assert abs(loss_slope(flat)["slope_pct_per_1000"]) < 1e-9
    with pytest.raises(ValueError, match="need at least 3"):
        loss_slope({"step": [0, 1], "loss": [1.0, 0.5]})


def test_linear_decay_tail_anneals_the_last_steps_only():
    from motionduet_lite.train import lr_at
    lrs = [lr_at(s, 100, 1.0, warmup=10, decay=40) for s in range(100)]
    assert lrs[9] == 1.0 and lrs[10:60] == [1.0] * 50                   # warm-up, then constant
    assert lrs[60] == 1.0 and lrs[99] == pytest.approx(1 / 40) and all(a > b for a, b in zip(lrs[60:], lrs[61:]))
    assert [lr_at(s, 100, 1.0, warmup=10) for s in range(100)][10:] == [1.0] * 90
    from motionduet_lite import config as C
    with pytest.raises(ValueError, match="vae.decay_steps"):
        C.load("smoke", ["vae.decay_steps=30"])                          # more than vae.steps (20)


def test_ema_resumes_exactly_and_leaves_the_model_holding_the_average(tmp_path):
    raw = make_model()
    T.train(raw, loss_fn(raw), steps=30, lr=1e-2, progress=False)                       # no average
    full_model = make_model()
    T.train(full_model, loss_fn(full_model), steps=30, lr=1e-2, progress=False, ema=0.9)
    assert all(not torch.equal(a, b) for a, b in zip(full_model.parameters(), raw.parameters()))
    # the same average by hand, from the raw weights of every step
    by_hand = make_model()
    shadow = {k: v.clone() for k, v in by_hand.state_dict().items()}
    step_model = make_model()
    for n in range(30):
        T.train(step_model, loss_fn(step_model), steps=n + 1, lr=1e-2, ckpt_dir=tmp_path / "one", progress=False)
        d = min(0.9, (1 + n) / (10 + n))
        for k, v in step_model.state_dict().items():
            shadow[k] = d * shadow[k] + (1 - d) * v
    for k, v in full_model.state_dict().items():
        torch.testing.assert_close(v, shadow[k], rtol=1e-5, atol=1e-6)
    # interrupted at 15 and resumed from disk: the same average as the uninterrupted run
    m1 = make_model()
    T.train(m1, loss_fn(m1), steps=15, lr=1e-2, ckpt_dir=tmp_path / "ck", save_every=5, progress=False, ema=0.9)
    assert (tmp_path / "ck" / "ema.safetensors").is_file()
    m2 = make_model()
    T.train(m2, loss_fn(m2), steps=30, lr=1e-2, ckpt_dir=tmp_path / "ck", save_every=5, progress=False, ema=0.9)
    for a, b in zip(m2.parameters(), full_model.parameters()):
        torch.testing.assert_close(a, b)
    with pytest.raises(ValueError, match="ema must be in"):
        T.train(make_model(), loss_fn(make_model()), steps=1, ema=1.0, progress=False)
