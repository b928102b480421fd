"""T2M evaluator: official checkpoint layout, a hand-computed forward pass, the contrastive loss, training."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from motionduet_lite import config
from motionduet_lite.eval import evaluator as ev
from motionduet_lite.eval import metrics
from motionduet_lite.eval.training import train_evaluator

torch.set_num_threads(1)

TINY = dataclasses.replace(config.load("smoke").eval, word_dim=6, text_hidden=5, motion_hidden=7,
                           movement_hidden=8, movement_latent=9, embed_dim=4)


def official_layout(word, pos, th, mh, mlat, mo_h, emb, pose=263):
    """Key -> shape of the T2M evaluator checkpoint, written out from networks/modules.py of
    EricGuo5513/text-to-motion (TextEncoderBiGRUCo, MovementConvEncoder, MotionEncoderBiGRUCo)."""
    def gru(h, i):
        return {f"gru.{w}_l0{s}": shp for s in ("", "_reverse") for w, shp in
                (("weight_ih", (3 * h, i)), ("weight_hh", (3 * h, h)), ("bias_ih", (3 * h,)), ("bias_hh", (3 * h,)))}

    def head(h):
        return {"output_net.0.weight": (h, 2 * h), "output_net.0.bias": (h,), "output_net.1.weight": (h,),
                "output_net.1.bias": (h,), "output_net.3.weight": (emb, h), "output_net.3.bias": (emb,),
                "hidden": (2, 1, h)}
    return {
        "text_encoder": {"pos_emb.weight": (word, pos), "pos_emb.bias": (word,), "input_emb.weight": (th, word),
                         "input_emb.bias": (th,), **gru(th, th), **head(th)},
        "movement_encoder": {"main.0.weight": (mh, pose - 4, 4), "main.0.bias": (mh,),
                             "main.3.weight": (mlat, mh, 4), "main.3.bias": (mlat,),
                             "out_net.weight": (mlat, mlat), "out_net.bias": (mlat,)},
        "motion_encoder": {"input_emb.weight": (mo_h, mlat), "input_emb.bias": (mo_h,), **gru(mo_h, mo_h), **head(mo_h)},
    }


def tiny_layout():
    c = TINY
    return official_layout(c.word_dim, c.pos_dim, c.text_hidden, c.movement_hidden, c.movement_latent,
                           c.motion_hidden, c.embed_dim)


def random_checkpoint(layout, seed=0):
    g = torch.Generator().manual_seed(seed)
    return {part: {k: 0.5 * torch.randn(shape, generator=g) for k, shape in keys.items()}
            for part, keys in layout.items()}


# ---- a from-scratch forward pass in numpy, from the checkpoint dict only ----
def _sig(x):
    return 0.5 * (1.0 + np.tanh(0.5 * x))


def _gru_last(sd, x, suffix, h0):
    W_ih, W_hh = sd[f"gru.weight_ih_l0{suffix}"].numpy(), sd[f"gru.weight_hh_l0{suffix}"].numpy()
    b_ih, b_hh = sd[f"gru.bias_ih_l0{suffix}"].numpy(), sd[f"gru.bias_hh_l0{suffix}"].numpy()
    H = h0.shape[0]
    h = h0.copy()
    for xt in x:
        gi, gh = W_ih @ xt + b_ih, W_hh @ h + b_hh
        r, z = _sig(gi[:H] + gh[:H]), _sig(gi[H:2 * H] + gh[H:2 * H])
        n = np.tanh(gi[2 * H:] + r * gh[2 * H:])
        h = (1 - z) * n + z * h
    return h


def _bigru_head(sd, x):  # x (len, H) -> (E,)
    h0 = sd["hidden"].numpy()[:, 0]
    h = np.concatenate([_gru_last(sd, x, "", h0[0]), _gru_last(sd, x[::-1], "_reverse", h0[1])])
    y = sd["output_net.0.weight"].numpy() @ h + sd["output_net.0.bias"].numpy()
    y = (y - y.mean()) / np.sqrt(y.var() + 1e-5) * sd["output_net.1.weight"].numpy() + sd["output_net.1.bias"].numpy()
    y = np.where(y > 0, y, 0.2 * y)
    return sd["output_net.3.weight"].numpy() @ y + sd["output_net.3.bias"].numpy()


def reference_text(sd, words, pos, length):
    x = words + pos @ sd["pos_emb.weight"].numpy().T + sd["pos_emb.bias"].numpy()
    x = x @ sd["input_emb.weight"].numpy().T + sd["input_emb.bias"].numpy()
    return _bigru_head(sd, x[:length])


def reference_motion(mv, mo, motion, length):
    x = torch.from_numpy(motion[:, :-4].T[None].copy())          # (1, 259, T): contacts dropped
    x = F.leaky_relu(F.conv1d(x, mv["main.0.weight"], mv["main.0.bias"], stride=2, padding=1), 0.2)
    x = F.leaky_relu(F.conv1d(x, mv["main.3.weight"], mv["main.3.bias"], stride=2, padding=1), 0.2)
    units = x[0].T.numpy() @ mv["out_net.weight"].numpy().T + mv["out_net.bias"].numpy()
    units = units @ mo["input_emb.weight"].numpy().T + mo["input_emb.bias"].numpy()
    return _bigru_head(mo, units[:length // 4])


def test_full_size_parameter_counts_match_t2m():
    # T2M paper table: text 4.1M, movement 1.8M, motion 15.7M (300-d GloVe words); exact counts by hand
    counts = ev.T2MEvaluator(config.load("paper").eval).parameter_counts()
    assert counts == {"text_encoder": 4_100_288, "movement_encoder": 1_842_688, "motion_encoder": 15_747_584}


def test_state_dict_names_and_shapes_are_the_official_layout():
    ours = ev.T2MEvaluator(TINY).official_state_dict()
    layout = tiny_layout()
    assert set(ours) == set(layout)
    for part in layout:
        assert {k: tuple(v.shape) for k, v in ours[part].items()} == layout[part], part


def test_official_checkpoint_loads_and_gives_the_hand_computed_output(tmp_path):
    ckpt = random_checkpoint(tiny_layout())
    path = tmp_path / "finest.tar"
    torch.save({**ckpt, "epoch": 3, "iter": 10}, path)            # official files carry epoch/iter too
    model = ev.freeze(ev.T2MEvaluator(TINY).load_official(path))
    rng = np.random.default_rng(1)
    B, L, T = 3, 9, 24
    words = rng.normal(size=(B, L, TINY.word_dim)).astype(np.float32)
    pos = np.eye(15, dtype=np.float32)[rng.integers(0, 15, size=(B, L))]
    cap_lens = np.array([4, 9, 6])
    motions = rng.normal(size=(B, T, 263)).astype(np.float32)
    m_lens = np.array([24, 12, 17])                                 # 17 -> 4 units (T2M floors to unit_length)
    with torch.no_grad():
        t, m = model(torch.from_numpy(words), torch.from_numpy(pos), torch.from_numpy(cap_lens),
                     torch.from_numpy(motions), torch.from_numpy(m_lens))
    for i in range(B):
        np.testing.assert_allclose(t[i].numpy(), reference_text(ckpt["text_encoder"], words[i], pos[i], cap_lens[i]),
                                   rtol=1e-4, atol=1e-5)
        np.testing.assert_allclose(m[i].numpy(), reference_motion(ckpt["movement_encoder"], ckpt["motion_encoder"],
                                                                  motions[i], m_lens[i]), rtol=1e-4, atol=1e-5)


def test_checkpoint_with_wrong_sizes_or_missing_part_fails_clearly():
    ckpt = random_checkpoint(official_layout(6, 15, 5, 8, 9, 7, 4))
    bigger = dataclasses.replace(TINY, text_hidden=6)
    with pytest.raises(ValueError, match="text_encoder"):
        ev.T2MEvaluator(bigger).load_official(ckpt)
    with pytest.raises(ValueError, match="missing"):
        ev.T2MEvaluator(TINY).load_official({"text_encoder": ckpt["text_encoder"]})
    with pytest.raises(FileNotFoundError):
        ev.T2MEvaluator(TINY).load_official("/nonexistent/finest.tar")


def _batch(B=5, L=8, T=20, seed=0, cfg=TINY):
    g = torch.Generator().manual_seed(seed)
    return dict(word_embs=torch.randn(B, L, cfg.word_dim, generator=g),
                pos_onehot=torch.eye(15)[torch.randint(0, 15, (B, L), generator=g)],
                cap_lens=torch.randint(2, L + 1, (B,), generator=g),
                motions=torch.randn(B, T, 263, generator=g), m_lens=torch.randint(8, T + 1, (B,), generator=g))


def test_outputs_keep_input_order_and_ignore_text_padding():
    model = ev.freeze(ev.T2MEvaluator(TINY))
    b = _batch()
    t, m = model(**b)
    perm = torch.tensor([3, 0, 4, 1, 2])
    t2, m2 = model(**{k: v[perm] for k, v in b.items()})
    torch.testing.assert_close(t2, t[perm])
    torch.testing.assert_close(m2, m[perm])
    noisy = b["word_embs"].clone()
    for i, n in enumerate(b["cap_lens"]):
        noisy[i, n:] = 100.0                              # garbage after the caption's end
    torch.testing.assert_close(model.embed_text(noisy, b["pos_onehot"], b["cap_lens"]), t)


def test_bad_inputs_give_clear_errors():
    model = ev.T2MEvaluator(TINY)
    b = _batch()
    with pytest.raises(ValueError, match="263"):
        model.embed_motion(b["motions"][..., :259], b["m_lens"])
    nan = b["motions"].clone()
    nan[0, 0, 0] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        model.embed_motion(nan, b["m_lens"])
    with pytest.raises(ValueError, match="empty"):
        model.embed_motion(torch.zeros(0, 20, 263), torch.zeros(0, dtype=torch.long))
    with pytest.raises(ValueError, match="lengths"):
        model.embed_motion(b["motions"], torch.full((5,), 3))          # shorter than one unit (4 frames)
    with pytest.raises(ValueError, match="word_embs"):
        model.embed_text(b["word_embs"][..., :3], b["pos_onehot"], b["cap_lens"])
    with pytest.raises(ValueError, match="cap_lens"):
        model.embed_text(b["word_embs"], b["pos_onehot"], torch.full((5,), 99))


def test_contrastive_loss_on_hand_made_embeddings():
    t = torch.tensor([[0.0, 0.0], [3.0, 4.0]])
    out = ev.contrastive_loss(t, t.clone(), margin=10.0, shift=1)
    assert out["loss_pos"].item() < 1e-10                     # matched pairs coincide
    assert out["loss_neg"].item() == pytest.approx(25.0, rel=1e-5)   # d = 5 -> (10 - 5)^2
    far = ev.contrastive_loss(t * 3, t * 3, margin=10.0, shift=1)    # negatives 15 apart: beyond the margin
    assert far["loss_neg"].item() == 0.0
    m = torch.tensor([[1.0, 0.0], [3.0, 6.0]])                        # d_pos = 1 and 2
    out = ev.contrastive_loss(t, m, margin=10.0, shift=1)
    # negatives: t0 vs m1 = |(3, 6)| = sqrt(45); t1 vs m0 = |(2, 4)| = sqrt(20)
    expect_neg = ((10 - 45 ** 0.5) ** 2 + (10 - 20 ** 0.5) ** 2) / 2
    assert out["loss_pos"].item() == pytest.approx(2.5, rel=1e-4)
    assert out["loss_neg"].item() == pytest.approx(expect_neg, rel=1e-4)
    assert out["loss"].item() == pytest.approx(2.5 + expect_neg, rel=1e-4)
    for _ in range(20):                                              # random shifts never pair i with i
        assert ev.contrastive_loss(t, t.clone())["loss_neg"].item() == pytest.approx(25.0, rel=1e-5)
    with pytest.raises(ValueError):
        ev.contrastive_loss(t[:1], t[:1])
    with pytest.raises(ValueError, match="shift"):
        ev.contrastive_loss(t, t, shift=0)


def toy_pairs(n, cfg, seed):
    """Captions of two 'words' (a, b); the motion is a fixed pattern P[a] + Q[b] plus noise, 16..32 frames."""
    g = torch.Generator().manual_seed(seed)
    vocab = torch.Generator().manual_seed(123)                        # the same 'language' for train and test
    W = torch.randn(16, cfg.word_dim, generator=vocab)
    P, Q = torch.randn(8, 263, generator=vocab), torch.randn(8, 263, generator=vocab)
    a, b = torch.randint(0, 8, (n,), generator=g), torch.randint(8, 16, (n,), generator=g)
    words = torch.zeros(n, 4, cfg.word_dim)
    words[:, 0], words[:, 1] = W[a], W[b]
    pos = torch.zeros(n, 4, 15)
    pos[:, :2, 1] = 1.0
    m_lens = torch.randint(4, 9, (n,), generator=g) * 4
    motions = (P[a] + Q[b - 8])[:, None, :] + 0.5 * torch.randn(n, 32, 263, generator=g)
    motions = motions * (torch.arange(32)[None, :, None] < m_lens[:, None, None])
    return dict(word_embs=words, pos_onehot=pos, cap_lens=torch.full((n,), 2), motions=motions, m_lens=m_lens)


def test_tiny_evaluator_learns_better_than_chance():
    cfg = dataclasses.replace(config.load("smoke").eval, word_dim=8, text_hidden=16, motion_hidden=16,
                              movement_hidden=16, movement_latent=16, embed_dim=8, movement_steps=20,
                              steps=250, lr=2e-3, batch_size=32)
    train = toy_pairs(512, cfg, seed=0)
    loader = [{k: v[i:i + 32] for k, v in train.items()} for i in range(0, 512, 32)]
    model, history = train_evaluator(loader, cfg)
    assert not any(p.requires_grad for p in model.parameters()) and not model.training
    first = np.mean([h["loss"] for h in history if h["stage"] == "contrastive"][:20])
    last = np.mean([h["loss"] for h in history if h["stage"] == "contrastive"][-20:])
    assert last < 0.5 * first
    test = toy_pairs(256, cfg, seed=1)
    with torch.no_grad():
        t, m = model(**test)
    r_prec, _, _ = metrics.r_precision_and_mm_dist(t.numpy(), m.numpy(), 32)
    assert r_prec[0] > 5 / 32, r_prec          # chance is 1/32 per batch
    assert r_prec[2] > r_prec[0]


def test_save_and_load_round_trip(tmp_path):
    model = ev.freeze(ev.T2MEvaluator(TINY))
    ev.save(model, tmp_path / "evaluator", extra={"steps": 0})
    back = ev.load(tmp_path / "evaluator")
    assert back.cfg == TINY and not back.training
    b = _batch()
    for x, y in zip(model(**b), back(**b)):
        torch.testing.assert_close(x, y)
    with pytest.raises(FileNotFoundError, match="train the evaluator"):
        ev.load(tmp_path / "nothing")
