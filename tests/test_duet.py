"""DUET branches: FFT identity at a unit filter and phase untouched, DMM routing, V = 0 fallback."""
import pytest
import torch

from motionduet_lite.models import DUET, dmm
from motionduet_lite.models.duet import FFTBranch


def test_fft_unit_filter_is_identity():
    torch.manual_seed(0)
    for n in (4, 7, 8):                                   # even and odd token counts
        branch = FFTBranch(n, 16)
        r = torch.randn(3, n, 16)
        assert torch.allclose(branch(r), r, atol=1e-6)


def test_fft_filter_changes_magnitude_not_phase():
    torch.manual_seed(0)
    branch = FFTBranch(8, 4)
    with torch.no_grad():
        branch.magnitude.copy_(torch.rand(5, 4) + 0.2)
    r = torch.randn(2, 8, 4)
    spec_in, spec_out = torch.fft.rfft(r, dim=1), torch.fft.rfft(branch(r), dim=1)
    assert torch.allclose(spec_out.abs(), spec_in.abs() * branch.magnitude, atol=1e-5)
    assert torch.allclose(torch.angle(spec_out[:, 1:4]), torch.angle(spec_in[:, 1:4]), atol=1e-4)
    with torch.no_grad():                                  # a low-pass filter smooths the sequence
        branch.magnitude.zero_()
        branch.magnitude[0] = 1.0
    assert torch.allclose(branch(r), r.mean(1, keepdim=True).expand_as(r), atol=1e-6)


def test_dmm_picks_by_distance():
    r_o = torch.tensor([[[1.0, 0.0], [1.0, 0.0]]])
    r_b = torch.tensor([[[0.0, 1.0], [0.0, 1.0]]])
    fused = torch.tensor([[[0.9, 0.1], [0.2, 0.8]]])       # token 0 near text, token 1 near video
    out, keep = dmm(fused, r_o, r_b, "closer")
    assert keep.tolist() == [[True, False]] and torch.equal(out[0, 0], r_o[0, 0]) and torch.equal(out[0, 1], r_b[0, 1])
    out, keep = dmm(fused, r_o, r_b, "literal")           # the equation as printed keeps the farther one
    assert keep.tolist() == [[False, True]]
    with pytest.raises(ValueError, match="reading"):
        dmm(fused, r_o, r_b, "nearest")


@pytest.mark.parametrize("reading", ["closer", "literal"])
def test_v_zero_routes_to_text_only_in_closer_reading(reading):
    torch.manual_seed(0)
    duet = DUET(text_dim=12, video_dim=6, video_tokens=4, dim=8, dmm_reading=reading)
    text = torch.randn(3, 12)
    H, info = duet(text, torch.zeros(3, 4, 6))
    assert H.shape == (3, 8, 8)                            # same structure as with video
    assert torch.equal(info["r_b"], torch.zeros_like(info["r_b"]))      # no bias on the video map
    if reading == "closer":                                # the promised fallback: R_DMM = R_o (text)
        assert info["keep_text"].all() and torch.equal(info["r_dmm"], info["r_o"])
    else:                                                  # literal: routes to the all-zero video
        assert not info["keep_text"].any() and torch.equal(info["r_dmm"], torch.zeros_like(info["r_o"]))


def test_video_changes_h_and_routes_some_tokens_to_video():
    torch.manual_seed(0)
    duet = DUET(text_dim=12, video_dim=6, video_tokens=4, dim=8)
    text = torch.randn(16, 12)
    H0, _ = duet(text, torch.zeros(16, 4, 6))
    H1, info = duet(text, 3 * torch.randn(16, 4, 6))        # strong video: some tokens prefer it
    assert not torch.allclose(H0, H1)
    assert (~info["keep_text"]).any()
