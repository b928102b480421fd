"""The T2M evaluation loop: rows, replications, the Real row, JSON output, clear failures."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch

from motionduet_lite import config
from motionduet_lite.eval import evaluator as ev
from motionduet_lite.eval import protocol

torch.set_num_threads(1)

CFG = dataclasses.replace(config.load("smoke").eval, word_dim=6, text_hidden=8, motion_hidden=8, movement_hidden=8,
                          movement_latent=8, embed_dim=6, replications=3, r_precision_batch=8, diversity_pairs=10,
                          mm_texts=3, mm_repeats=4, mm_pairs=3)


def make_loader(n=24, B=8, seed=0):
    g = torch.Generator().manual_seed(seed)
    out = []
    for i in range(0, n, B):
        b = min(B, n - i)
        out.append(dict(word_embs=torch.randn(b, 5, CFG.word_dim, generator=g),
                        pos_onehot=torch.eye(15)[torch.randint(0, 15, (b, 5), generator=g)],
                        cap_lens=torch.randint(2, 6, (b,), generator=g),
                        motions=torch.randn(b, 16, 263, generator=g), m_lens=torch.randint(2, 5, (b,), generator=g) * 4,
                        captions=[f"caption {i + j}" for j in range(b)]))
    return out


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return ev.freeze(ev.T2MEvaluator(CFG))


def noisy_generator(batch):
    g = torch.Generator().manual_seed(int(torch.randint(0, 10**6, (1,))))
    return batch["motions"] + 0.5 * torch.randn(batch["motions"].shape, generator=g), batch["m_lens"]


def test_evaluate_returns_json_with_real_row_and_intervals(model):
    res = protocol.evaluate({"Noisy": noisy_generator, "Copy": protocol.real_generator}, make_loader(), model, CFG)
    json.dumps(res)                                                   # JSON-able as is
    assert list(res["rows"]) == ["Real", "Noisy", "Copy"]
    real, noisy, copy = (res["rows"][k] for k in ("Real", "Noisy", "Copy"))
    assert "MultiModality" not in real and "MultiModality" in noisy
    assert real["FID"]["mean"] == pytest.approx(0.0, abs=1e-6)      # deterministic loader: same motions twice
    assert noisy["FID"]["mean"] > 1e-3
    for m in ("R_precision_top1", "R_precision_top3", "MM_Dist", "Diversity", "FID"):
        assert len(real[m]["values"]) == 3
        assert real[m]["mean"] == pytest.approx(copy[m]["mean"])        # copying the real motions = Real row
        assert real[m]["interval"] >= 0
    assert copy["MultiModality"]["mean"] == 0.0                       # a deterministic generator has no MM
    assert noisy["MultiModality"]["mean"] > 0
    assert 0 <= real["R_precision_top1"]["mean"] <= real["R_precision_top2"]["mean"] <= real["R_precision_top3"]["mean"] <= 1
    assert protocol.format_row(real)["FID"].startswith("0.000 ±")


def test_format_row_prints_values_that_round_to_zero_without_a_sign():
    row = {"FID": {"mean": -3e-9, "interval": 1e-12}, "MM_Dist": {"mean": -0.0126, "interval": 0.0049}}
    assert protocol.format_row(row) == {"FID": "0.000 ± 0.000", "MM_Dist": "-0.013 ± 0.005"}
    assert protocol.format_row({"FID": {"mean": -0.04, "interval": 0.01}}, digits=1)["FID"] == "0.0 ± 0.0"


def test_replications_are_reproducible(model):
    a = protocol.evaluate({"Noisy": noisy_generator}, make_loader(), model, CFG, replications=2)
    b = protocol.evaluate({"Noisy": noisy_generator}, make_loader(), model, CFG, replications=2)
    assert a["rows"] == b["rows"]


def test_bad_generators_and_loaders_fail_clearly(model):
    def wrong_width(b):
        return b["motions"][..., :259], b["m_lens"]

    def nan(b):
        return b["motions"] * float("nan"), b["m_lens"]

    with pytest.raises(ValueError, match="generator 'W'.*263"):
        protocol.evaluate({"W": wrong_width}, make_loader(), model, CFG, replications=1)
    with pytest.raises(ValueError, match="generator 'N'.*NaN"):
        protocol.evaluate({"N": nan}, make_loader(), model, CFG, replications=1)
    with pytest.raises(ValueError, match="generator 'H'.*4 motions for 8"):
        protocol.evaluate({"H": lambda b: (b["motions"][:4], b["m_lens"][:4])}, make_loader(), model, CFG)
    with pytest.raises(ValueError, match="no samples"):
        protocol.evaluate({}, [], model, CFG)
    with pytest.raises(ValueError, match="Diversity needs more"):
        protocol.evaluate({}, make_loader(n=10), model, CFG)
    with pytest.raises(ValueError, match="R-precision needs"):
        protocol.evaluate({}, make_loader(n=6), model, dataclasses.replace(CFG, diversity_pairs=2))
    with pytest.raises(ValueError, match="mm_repeats"):
        protocol.evaluate({"Noisy": noisy_generator}, make_loader(), model, dataclasses.replace(CFG, mm_pairs=4))
    with pytest.raises(ValueError, match="keys"):
        protocol.evaluate({}, [{"motions": torch.zeros(2, 8, 263)}], model, CFG)


def test_end_to_end_on_a_humanml3d_folder(tmp_path):
    """dataset.HumanML3D -> WithWords (MiniLM word vectors) -> train a smoke evaluator -> evaluate, Real row."""
    from motionduet_lite import dataset
    from motionduet_lite.eval import words
    from motionduet_lite.eval.training import WithWords, train_evaluator

    rng = np.random.default_rng(0)
    (tmp_path / "new_joint_vecs").mkdir()
    (tmp_path / "texts").mkdir()
    ids = [f"{i:06d}" for i in range(12)]
    for i, cid in enumerate(ids):
        np.save(tmp_path / "new_joint_vecs" / f"{cid}.npy", rng.normal(size=(40 + 4 * i, 263)).astype(np.float32))
        (tmp_path / "texts" / f"{cid}.txt").write_text(
            f"a man walks forward.#a/DET man/NOUN walk/VERB forward/ADV#0.0#0.0\n"
            f"a person jumps {i} times.#a/DET person/NOUN jump/VERB {i}/NUM time/NOUN#0.0#0.0\n")
    np.save(tmp_path / "Mean.npy", np.zeros(263, np.float32))
    np.save(tmp_path / "Std.npy", np.ones(263, np.float32))
    for split in ("all", "train", "test"):
        (tmp_path / f"{split}.txt").write_text("\n".join(ids) + "\n")
    cfg = config.load("smoke").eval
    wv = words.WordVectorizer()
    train = WithWords(dataset.dataloader(dataset.HumanML3D(tmp_path, "train", seed=0), cfg.batch_size), wv)
    model, history = train_evaluator(train, cfg)
    assert len(history) == cfg.movement_steps + cfg.steps and np.isfinite([h["loss"] for h in history]).all()
    test = WithWords(dataset.dataloader(dataset.HumanML3D(tmp_path, "test", seed=1), 4, shuffle=False), wv)
    res = protocol.evaluate({"Noisy": noisy_generator}, test, model, cfg)
    assert set(res["rows"]) == {"Real", "Noisy"} and res["protocol"]["replications"] == cfg.replications
    assert np.isfinite(res["rows"]["Real"]["FID"]["mean"])            # random crops: small, not exactly 0
