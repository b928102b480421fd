"""Word vectors (MiniLM input embeddings) and T2M's POS / sos-eos conventions."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motionduet_lite.eval import words


@pytest.fixture(scope="module")
def wv():
    return words.WordVectorizer()


def test_word_vector_is_the_mean_of_its_wordpieces(wv):
    ids = wv.tokenizer("counterclockwise", add_special_tokens=False)["input_ids"]
    assert len(ids) > 1                                       # split into several wordpieces
    np.testing.assert_allclose(wv.word_vector("counterclockwise"), wv.table[ids].mean(axis=0), rtol=1e-6)
    assert wv.dim == 384 and wv.table.shape == (30522, 384)
    assert wv.word_vector("man") is wv.word_vector("man")    # cached


def test_pos_tags_and_vip_words_follow_t2m(wv):
    assert words.N_POS == 15 and sorted(words.POS_ENUMERATOR.values()) == list(range(15))
    _, pos = wv["kick/VERB"]
    assert pos.argmax() == words.POS_ENUMERATOR["Act_VIP"]   # VIP list overrides the tagger's tag
    assert wv["left/ADJ"][1].argmax() == words.POS_ENUMERATOR["Loc_VIP"]
    assert wv["leg/NOUN"][1].argmax() == words.POS_ENUMERATOR["Body_VIP"]
    assert wv["man/NOUN"][1].argmax() == words.POS_ENUMERATOR["NOUN"]
    assert wv["man/PROPN"][1].argmax() == words.POS_ENUMERATOR["OTHER"]   # tag outside the enumerator
    assert wv["a/DET"][1].sum() == 1.0


def test_unknown_word_gets_unk_vector_and_other(wv):
    vec, pos = wv["\u2603/NOUN"]                              # tokenizes to [UNK] only
    np.testing.assert_array_equal(vec, wv.unk_vector)
    assert pos.argmax() == words.POS_ENUMERATOR["OTHER"]


def test_encode_tokens_sos_eos_padding_and_crop(wv):
    toks = "a/DET man/NOUN kick/VERB something/PRON with/ADP his/DET left/ADJ leg/NOUN".split()
    w, p, n = words.encode_tokens(toks, wv)
    assert w.shape == (22, 384) and p.shape == (22, 15) and n == 10
    np.testing.assert_array_equal(w[0], wv.word_vector("sos"))
    np.testing.assert_array_equal(w[9], wv.word_vector("eos"))
    np.testing.assert_array_equal(w[10:], np.repeat(wv.unk_vector[None], 12, axis=0))
    assert (p[[0, 9, 10, 21]].argmax(1) == words.POS_ENUMERATOR["OTHER"]).all()
    np.testing.assert_array_equal(w[2], wv["man/NOUN"][0])
    long = ["walk/VERB"] * 25
    w, p, n = words.encode_tokens(long, wv)
    assert n == 22 and w.shape == (22, 384)                   # cropped to 20, plus sos and eos
    np.testing.assert_array_equal(w[21], wv.word_vector("eos"))
    we, po, lens = words.encode_batch([toks, long], wv)
    assert tuple(we.shape) == (2, 22, 384) and lens.tolist() == [10, 22]


def test_bad_tokens_fail_clearly(wv):
    with pytest.raises(ValueError, match="word/POS"):
        words.encode_tokens("a/DET man/NOUN", wv)
    with pytest.raises(ValueError, match="empty"):
        words.encode_tokens([], wv)
    with pytest.raises(ValueError, match="kick/VERB"):
        wv["kick"]
    with pytest.raises(ValueError, match="caption"):
        words.encode_batch([], wv)


def fake_glove(folder, vocab=("sos", "eos", "unk", "man", "kick"), order=None):
    """T2M's three GloVe files, small: vectors row r = [3r, 3r+1, 3r+2]; `order`: the row of each word."""
    import pickle

    folder.mkdir(parents=True, exist_ok=True)
    order = list(range(len(vocab))) if order is None else order
    np.save(folder / "our_vab_data.npy", np.arange(len(vocab) * 3, dtype=np.float32).reshape(len(vocab), 3))
    (folder / "our_vab_words.pkl").write_bytes(pickle.dumps(list(vocab)))
    (folder / "our_vab_idx.pkl").write_bytes(pickle.dumps(dict(zip(vocab, order))))
    return folder


def test_t2m_glove_folder_is_read_like_t2m(tmp_path, capsys):
    from motionduet_lite import cli

    fake_glove(tmp_path)
    with pytest.raises(ValueError, match=r"pickles .*not loaded by default .*motionduet-lite data convert-glove"):
        words.GloVeVectorizer(tmp_path)                               # no pickle without an opt-in
    assert cli.main(["data", "convert-glove", str(tmp_path)]) == 0
    assert capsys.readouterr().out.split() == [str(tmp_path / "our_vab_vectors.npy"), str(tmp_path / "our_vab_vocab.txt")]
    assert (tmp_path / "our_vab_vocab.txt").read_text().split() == ["sos", "eos", "unk", "man", "kick"]
    g = words.GloVeVectorizer(tmp_path)                               # the converted .npy form, by default
    w, p, n = words.encode_tokens(["a/DET", "man/NOUN", "kick/VERB"], g, max_text_len=20)
    assert g.dim == 3 and n == 5 and w.shape == (22, 3)
    np.testing.assert_array_equal(w[:5], [[0, 1, 2], [6, 7, 8], [9, 10, 11], [12, 13, 14], [3, 4, 5]])
    assert p[1].argmax() == words.POS_ENUMERATOR["OTHER"]        # 'a' not in this vocabulary -> unk, OTHER
    assert p[3].argmax() == words.POS_ENUMERATOR["Act_VIP"]
    opted = words.GloVeVectorizer(fake_glove(tmp_path / "raw"), allow_pickle=True)   # the explicit opt-in
    assert {k: v.tolist() for k, v in opted.word2vec.items()} == {k: v.tolist() for k, v in g.word2vec.items()}
    with pytest.raises(FileNotFoundError, match="our_vab_vectors.npy"):
        words.GloVeVectorizer(tmp_path / "missing")


def test_glove_conversion_follows_the_index_pickle(tmp_path):
    """Rows are re-ordered so that line k of the vocab is row k of the vectors, whatever T2M's index says."""
    fake_glove(tmp_path, vocab=("unk", "walk", "left"), order=[2, 0, 1])
    words.convert_glove(tmp_path)
    v = np.load(tmp_path / "our_vab_vectors.npy", allow_pickle=False)
    np.testing.assert_array_equal(v, [[6, 7, 8], [0, 1, 2], [3, 4, 5]])
    assert words.GloVeVectorizer(tmp_path).word_vector("walk").tolist() == [0, 1, 2]


def test_a_tampered_glove_pickle_runs_no_code(tmp_path):
    import pickle

    flag = tmp_path / "ran"

    class Evil:
        def __reduce__(self):
            return (Path.touch, (flag,))

    fake_glove(tmp_path)
    (tmp_path / "our_vab_words.pkl").write_bytes(pickle.dumps(["unk", Evil()]))
    for call in (lambda: words.convert_glove(tmp_path), lambda: words.GloVeVectorizer(tmp_path, allow_pickle=True)):
        with pytest.raises(ValueError, match=r"our_vab_words.pkl: not a plain T2M GloVe pickle .*refusing"):
            call()
    assert not flag.exists()
    assert not (tmp_path / "our_vab_vectors.npy").exists()           # nothing half-converted


def test_bad_glove_files_are_named(tmp_path):
    fake_glove(tmp_path)
    (tmp_path / "our_vab_idx.pkl").write_bytes(__import__("pickle").dumps({"sos": 0, "eos": 1, "unk": 9}))
    with pytest.raises(ValueError, match=r"our_vab_idx.pkl: word 'unk': expected a row in 0..4"):
        words.convert_glove(tmp_path)
    fake_glove(tmp_path)
    words.convert_glove(tmp_path)
    (tmp_path / "our_vab_vocab.txt").write_text("sos\nunk\n")
    with pytest.raises(ValueError, match=r"our_vab_vocab.txt: 2 words; expected 5"):
        words.GloVeVectorizer(tmp_path)
