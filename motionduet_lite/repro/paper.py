"""The paper's own numbers: every table of MotionDuet, transcribed from its LaTeX source, oddities kept.

Each table is a PaperTable of PaperRows; a row carries the label the paper prints, the key of the result
of ours that reproduces it (None for rows we do not rerun, e.g. other methods), and {metric: (mean, ±)}
exactly as printed (a "--" cell is simply absent). Metric names are eval/protocol.py's METRICS.
Nothing here is corrected: where the paper contradicts itself, the numbers stay as printed and PAPER_NOTES
says so, under the table's name. repro/tables.py puts our results beside these rows.
Walkthrough: notebooks/10_tables.ipynb.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..config import ExperimentConfig
from .keys import PERTURBATIONS, ResultKey

# same names and order as eval/protocol.py METRICS (tests/test_tables.py checks it)
METRICS = ("R_precision_top1", "R_precision_top2", "R_precision_top3", "FID", "MM_Dist", "Diversity",
           "MultiModality")
LABELS = {"R_precision_top1": "R@1", "R_precision_top2": "R@2", "R_precision_top3": "R@3", "FID": "FID",
          "MM_Dist": "MM Dist", "Diversity": "Diversity", "MultiModality": "MM"}
ARROWS = {"R_precision_top1": "↑", "R_precision_top2": "↑", "R_precision_top3": "↑", "FID": "↓",
          "MM_Dist": "↓", "Diversity": "→", "MultiModality": "↑"}          # →: closer to Real is better
SHORT = ("R_precision_top3", "FID", "MM_Dist")     # the main text's three-column tables


# ---- keys of our results (the "name" or an "alias" in a result JSON, see repro/tables.py) -------------------
# the strings are ResultKey(...).key (repro/keys.py), the one typed name of a result everywhere
def fusion_key(name: str) -> str:
    """A fusion variant of models/fusion.py FUSIONS, trained on the filtered data without DASH (Tab. 2)."""
    return ResultKey.fusion(name).key


def guidance_key(kind: str, p: float, omega: float) -> str:
    """Auto-guidance with a weak model made by `kind` (dropout | noise) at rate/std p, weight omega (Tab. 5)."""
    if kind not in PERTURBATIONS:
        raise ValueError(f"guidance kind must be dropout | noise, got {kind!r}")
    return ResultKey.guidance(kind, p, omega).key


def lambda_key(lam: float) -> str:
    """DASH weight lambda_DASH (App. D.1)."""
    return ResultKey.lambda_dash(lam).key


CFG_KEY = ResultKey.cfg().key     # classifier-free guidance (paper: scale 6.5; ours: the run's cfg_scale)


@dataclass(frozen=True)
class PaperRow:
    label: str                     # as printed (LaTeX markup dropped)
    key: str | None                # our result key; None: not rerun here
    values: dict = field(default_factory=dict)   # metric -> (mean, ±) as printed


@dataclass(frozen=True)
class PaperTable:
    name: str                      # our file name in figures/
    latex_label: str               # \label{...} in the source
    where: str                     # where it sits in the paper
    title: str
    metrics: tuple[str, ...]
    rows: tuple[PaperRow, ...]
    extra_family: str | None = None    # results of this key family (ResultKey.family) join the table (sweeps)


def _r(label: str, key: str | None, metrics: tuple[str, ...], *cells) -> PaperRow:
    """One row: cells are (mean, ±) pairs in `metrics` order, None where the paper prints "--"."""
    if len(cells) != len(metrics):
        raise ValueError(f"row {label!r}: {len(cells)} cells for {len(metrics)} metrics")
    return PaperRow(label, key, {m: c for m, c in zip(metrics, cells) if c is not None})


F, S = METRICS, SHORT
REAL = _r("Real", "real", F, (.511, .003), (.703, .003), (.797, .003), (.002, .000), (2.974, .008),
          (9.503, .000), None)
REAL_FILT = _r("Real-filtering", "real_filtered", F, (.490, .003), (.684, .003), (.772, .002), (.002, .000),
               (2.954, .010), (9.492, .002), None)

COMPARISON = PaperTable("comparison", "tab:comparison", "Tab. 1 (main text)",
                        "Comparison on HumanML3D (dagger: text only at test time)", F, (
    REAL,
    _r("T2M", None, F, (.457, .002), (.639, .003), (.740, .004), (1.067, .024), (3.340, .008), (9.188, .002),
       (2.090, .018)),
    _r("MDM", None, F, (.320, .005), (.498, .004), (.611, .004), (.544, .024), (5.566, .027), (9.559, .086),
       (2.799, .018)),
    _r("Fg-T2M", None, F, (.492, .002), (.683, .003), (.783, .004), (.243, .024), (3.109, .007), (9.278, .072),
       (1.614, .049)),
    _r("MotionDiffuse", None, F, (.491, .001), (.681, .001), (.782, .001), (.630, .024), (3.113, .001),
       (9.410, .059), (1.553, .042)),
    _r("MotionGPT", None, F, (.492, .002), (.681, .003), (.778, .004), (.232, .024), (3.096, .024),
       (9.602, .071), (2.008, .071)),
    _r("CrossDiff", None, F, (.447, .002), (.629, .003), (.730, .004), (.216, .024), (3.358, .024),
       (9.577, .071), (2.620, .071)),
    _r("MoMask", None, F, (.504, .002), (.699, .003), (.797, .004), (.082, .024), (3.050, .024), (9.549, .071),
       (1.241, .071)),
    _r("Baseline", "baseline", F, (.481, .003), (.673, .003), (.772, .002), (.473, .013), (3.196, .010),
       (9.724, .082), (2.413, .079)),
    _r("Our†", "ours_text_only", F, (.492, .005), (.685, .003), (.786, .003), (.213, .024), (3.176, .010),
       (9.540, .071), (2.464, .018)),
    _r("Our", "ours", F, (.497, .003), (.698, .003), (.795, .003), (.179, .024), (3.154, .010), (9.532, .080),
       (2.496, .018)),
    REAL_FILT,
    _r("Baseline-filtering", "baseline_filtered", F, (.446, .003), (.628, .003), (.734, .002), (.396, .024),
       (3.156, .010), (9.710, .071), (2.433, .018)),
    _r("Our-filtering†", "ours_filtered_text_only", F, (.460, .003), (.648, .003), (.754, .003), (.102, .012),
       (3.135, .010), (9.555, .071), (2.860, .071)),
    _r("Our-filtering", "ours_filtered", F, (.474, .003), (.668, .003), (.764, .003), (.084, .012),
       (3.089, .010), (9.527, .071), (2.576, .071)),
))

FUSION = PaperTable("fusion", "tab:fusion_strategies", "Tab. 2 (main text)",
                    "Fusion strategies (filtered data, no DASH)", S, (
    _r("Real-filtering", "real_filtered", S, (.772, .002), (.002, .000), (2.954, .010)),
    _r("Element-Wise Add", fusion_key("add"), S, (.747, .003), (.168, .012), (3.388, .010)),
    _r("+ DMM", fusion_key("add+dmm"), S, (.750, .003), (.204, .012), (3.256, .010)),
    _r("+ FFT", fusion_key("add+dmm+fft"), S, (.750, .003), (.163, .012), (3.178, .010)),
    _r("+ Identity", fusion_key("add+dmm+fft+identity"), S, (.752, .003), (.147, .012), (3.124, .010)),
    _r("+ Conv", fusion_key("duet"), S, (.755, .003), (.101, .024), (3.087, .010)),
))

# App. D.4: each repeated base row ("Concat" x4, "Element-Wise Addition" x3, "+ DMM" x2) is kept once.
FUSION_FULL = PaperTable("fusion_full", "tab:fusion_strategies_full", "App. D.4",
                         "All fusion strategies (filtered data, no DASH)", F, (
    REAL_FILT,
    _r("Concat", fusion_key("concat"), F, (.463, .003), (.652, .003), (.742, .003), (.192, .012), (3.296, .010),
       (9.687, .071), (2.412, .071)),
    _r("Concat + Cross-Attn", fusion_key("concat+cross_attn"), F, (.380, .002), (.568, .002), (.684, .002),
       (.707, .024), (3.652, .010), (9.308, .071), (3.276, .018)),
    _r("Concat + FFT", fusion_key("concat+fft"), F, (.430, .003), (.626, .003), (.726, .003), (.364, .012),
       (3.392, .010), (9.703, .071), (2.640, .071)),
    _r("Concat + DMM", fusion_key("concat+dmm"), F, (.466, .002), (.651, .002), (.749, .002), (.131, .024),
       (3.132, .010), (9.643, .071), (2.346, .018)),
    _r("Concat + Self-Attn", fusion_key("concat+self_attn"), F, (.433, .003), (.622, .003), (.714, .003),
       (.222, .012), (3.314, .010), (9.763, .071), (2.380, .071)),
    _r("Concat + Self-Attn + DMM", fusion_key("concat+self_attn+dmm"), F, (.432, .003), (.613, .003),
       (.721, .003), (.228, .012), (3.320, .010), (9.737, .071), (2.390, .071)),
    _r("Hadamard Product", fusion_key("hadamard"), F, (.441, .003), (.636, .003), (.741, .003), (.243, .012),
       (3.219, .010), (9.393, .071), (2.370, .071)),
    _r("Hadamard + FFT", fusion_key("hadamard+fft"), F, (.443, .003), (.661, .003), (.743, .003), (.292, .012),
       (3.226, .010), (9.319, .071), (2.434, .071)),
    _r("Hadamard + FFT + DMM", fusion_key("hadamard+fft+dmm"), F, (.438, .003), (.623, .003), (.727, .003),
       (.280, .012), (3.311, .010), (9.901, .071), (2.347, .071)),
    _r("Element-Wise Addition", fusion_key("add"), F, (.452, .003), (.632, .003), (.747, .003), (.168, .012),
       (3.388, .010), (9.617, .017), (2.321, .071)),
    _r("Add + FFT", fusion_key("add+fft"), F, (.435, .003), (.634, .003), (.743, .003), (.204, .012),
       (3.256, .010), (9.430, .017), (2.352, .071)),
    _r("Add + DMM", fusion_key("add+dmm"), F, (.451, .003), (.643, .003), (.750, .003), (.204, .012),
       (3.256, .010), (9.445, .017), (2.402, .071)),
    # 2nd block's "+ DMM / + FFT" (2em indent): by the caption's rule the same recipe as the last block's
    # "+ DMM, + FFT", but other numbers; we keep it as a paper-only row (see PAPER_NOTES)
    _r("Add + DMM + FFT (block 6)", None, F, (.435, .003), (.630, .003), (.744, .003), (.254, .012),
       (3.299, .010), (9.624, .017), (2.402, .071)),
    _r("Add + DMM + FFT", fusion_key("add+dmm+fft"), F, (.453, .003), (.648, .003), (.750, .003), (.163, .012),
       (3.178, .010), (9.691, .071), (2.447, .071)),
    _r("Add + DMM + FFT + Identity", fusion_key("add+dmm+fft+identity"), F, (.459, .003), (.652, .003),
       (.752, .003), (.147, .012), (3.124, .010), (9.677, .071), (2.347, .071)),
    _r("+ Conv (DUET)", fusion_key("duet"), F, (.473, .003), (.664, .003), (.755, .003), (.101, .024),
       (3.087, .010), (9.472, .071), (2.460, .071)),
))

COMPONENTS = PaperTable("components", "tab:ablation_no_mm", "Tab. 3 (main text)", "Each component", S, (
    _r("Real", "real", S, (.797, .003), (.002, .000), (2.974, .008)),
    _r("Baseline", "baseline", S, (.772, .002), (.473, .024), (3.196, .010)),
    _r("+ Filtering", "baseline_filtered", S, (.734, .002), (.396, .024), (3.156, .010)),
    _r("Real-filtering", "real_filtered", S, (.772, .002), (.002, .000), (2.954, .010)),
    _r("+ Video", fusion_key("concat"), S, (.742, .003), (.192, .012), (3.296, .010)),
    _r("+ DUET", fusion_key("duet"), S, (.755, .003), (.101, .024), (3.087, .010)),
    _r("+ DASH Loss", "ours_filtered", S, (.764, .003), (.084, .012), (3.089, .010)),
))

COMPONENTS_FULL = PaperTable("components_full", "tab:ablation_D.6.", "App. D.6", "Each component", F, (
    _r("Real", "real", F, (.511, .003), (.703, .003), (.797, .003), (.002, .000), (2.974, .008), (9.503, .065),
       None),
    _r("Baseline", "baseline", F, (.481, .003), (.673, .003), (.772, .002), (.473, .024), (3.196, .010),
       (9.724, .071), (2.413, .018)),
    _r("+ Filtering", "baseline_filtered", F, (.446, .003), (.628, .003), (.734, .002), (.396, .024),
       (3.156, .010), (9.710, .071), (2.433, .018)),
    _r("Real-filtering", "real_filtered", F, (.490, .003), (.684, .003), (.772, .002), (.002, .000),
       (2.954, .010), (9.492, .081), None),
    _r("+ Video", fusion_key("concat"), F, (.463, .003), (.652, .003), (.742, .003), (.192, .012),
       (3.296, .010), (9.687, .071), (2.412, .071)),
    _r("+ DUET", fusion_key("duet"), F, (.473, .003), (.664, .003), (.755, .003), (.101, .024), (3.087, .010),
       (9.472, .071), (2.460, .071)),
    _r("+ DASH Loss", "ours_filtered", F, (.474, .003), (.668, .003), (.764, .003), (.084, .012),
       (3.089, .010), (9.527, .071), (2.576, .071)),
))

# paper: ViT-G (VideoMAEv2, 1B) fine-tuned / frozen, ViT-B distilled from it; ours: the big and small lite ViTs
VIDEO_ENCODERS = PaperTable("video_encoders", "tab:video_encoder_1", "Tab. 4 (main text)", "Video encoders", S, (
    _r("Real", "real", S, (.797, .003), (.002, .000), (2.974, .008)),
    _r("MLD (Baseline)", "baseline", S, (.772, .002), (.473, .013), (3.196, .010)),
    _r("ViT-G (fine-tuned)", "encoder:big_finetuned", S, (.795, .003), (.179, .024), (3.154, .010)),
    _r("ViT-G (frozen)", "encoder:big_zeroshot", S, (.751, .003), (.238, .024), (3.334, .010)),
    _r("ViT-B (fine-tuned)", "encoder:small_distilled", S, (.782, .003), (.182, .012), (3.178, .010)),
))

VIDEO_ENCODERS_FULL = PaperTable("video_encoders_full", "tab:video_encoder", "App. D.5", "Video encoders",
                                 F, (
    REAL,
    _r("MLD (Baseline)", "baseline", F, (.481, .003), (.673, .003), (.772, .002), (.473, .013), (3.196, .010),
       (9.724, .082), (2.413, .079)),
    _r("VIT-G with fine-turing", "encoder:big_finetuned", F, (.497, .003), (.698, .003), (.795, .003),
       (.179, .024), (3.154, .010), (9.532, .080), (2.496, .018)),
    _r("VIT-G without fine-turing", "encoder:big_zeroshot", F, (.446, .003), (.643, .003), (.751, .003),
       (.238, .024), (3.334, .010), (9.653, .071), (2.654, .018)),
    _r("VIT-B with fine-turing", "encoder:small_distilled", F, (.486, .003), (.679, .003), (.782, .003),
       (.182, .012), (3.178, .010), (9.574, .071), (2.438, .071)),
))

GUIDANCE = PaperTable("guidance", "tab:Hyperparameters_2", "Tab. 5 (main text)",
                      "Auto-guidance: best omega per weak model, and CFG", S, (
    _r("Real-filtering", "real_filtered", S, (.772, .002), (.002, .000), (2.954, .010)),
    _r("D1 5%, ω 1.25", guidance_key("dropout", 0.05, 1.25), S, (.764, .003), (.084, .012), (3.089, .010)),
    _r("D2 10%, ω 0.75", guidance_key("dropout", 0.10, 0.75), S, (.755, .004), (.102, .020), (3.090, .012)),
    _r("ε1 5%, ω 1.25", guidance_key("noise", 0.05, 1.25), S, (.743, .003), (.101, .020), (3.088, .011)),
    _r("ε1 10%, ω 1.00", guidance_key("noise", 0.10, 1.00), S, (.737, .004), (.134, .022), (3.103, .012)),
    _r("CFG, ω 6.5", CFG_KEY, S, (.737, .004), (.133, .023), (3.088, .012)),
))

_SWEEP = {   # (kind, p, label) -> omega -> 7 cells, App. D.2 in print order
    ("dropout", 0.05, "D1 5%"): {
        0.75: ((.462, .005), (.651, .006), (.742, .005), (.121, .022), (3.095, .014), (9.320, .077), (2.543, .065)),
        1.00: ((.469, .004), (.657, .004), (.744, .003), (.142, .018), (3.082, .009), (9.355, .069), (2.580, .073)),
        1.25: ((.474, .003), (.668, .003), (.764, .003), (.084, .012), (3.089, .010), (9.527, .071), (2.576, .071)),
        1.50: ((.463, .005), (.654, .005), (.745, .005), (.102, .024), (3.100, .015), (9.310, .073), (2.598, .068)),
        1.75: ((.469, .004), (.657, .004), (.749, .003), (.097, .018), (3.082, .009), (9.355, .069), (2.513, .073)),
    },
    ("dropout", 0.10, "D2 10%"): {
        0.75: ((.468, .004), (.662, .003), (.755, .004), (.102, .020), (3.090, .012), (9.480, .075), (2.572, .068)),
        1.00: ((.473, .003), (.666, .003), (.758, .003), (.132, .019), (3.082, .011), (9.503, .070), (2.579, .071)),
        1.25: ((.474, .003), (.668, .003), (.760, .003), (.153, .018), (3.089, .010), (9.510, .072), (2.580, .069)),
        1.50: ((.471, .004), (.663, .003), (.756, .004), (.113, .022), (3.088, .011), (9.495, .071), (2.575, .070)),
        1.75: ((.469, .003), (.661, .004), (.753, .003), (.323, .021), (3.085, .010), (9.485, .073), (2.570, .068)),
    },
    ("noise", 0.05, "ε1 5%"): {
        0.75: ((.458, .005), (.645, .005), (.735, .004), (.102, .023), (3.095, .013), (9.315, .074), (2.727, .069)),
        1.00: ((.464, .004), (.650, .004), (.740, .004), (.132, .022), (3.090, .012), (9.345, .070), (2.575, .070)),
        1.25: ((.467, .004), (.653, .003), (.743, .003), (.101, .020), (3.088, .011), (9.355, .071), (2.576, .068)),
        1.50: ((.466, .004), (.654, .004), (.745, .004), (.173, .021), (3.090, .011), (9.350, .069), (2.573, .071)),
        1.75: ((.462, .004), (.648, .004), (.737, .004), (.152, .023), (3.092, .012), (9.338, .072), (2.571, .070)),
    },
    ("noise", 0.10, "ε1 10%"): {   # the paper labels this block ε1 too (it means ε2)
        0.75: ((.446, .005), (.643, .005), (.726, .004), (.143, .023), (3.135, .013), (9.853, .074), (2.767, .069)),
        1.00: ((.461, .004), (.643, .004), (.737, .004), (.134, .022), (3.103, .012), (9.338, .070), (2.687, .070)),
        1.25: ((.465, .004), (.646, .003), (.739, .003), (.165, .020), (3.132, .011), (9.285, .071), (2.523, .068)),
        1.50: ((.461, .004), (.649, .004), (.742, .004), (.198, .021), (3.138, .011), (9.380, .069), (2.543, .071)),
        1.75: ((.454, .004), (.643, .004), (.737, .004), (.182, .023), (3.132, .012), (9.398, .072), (2.592, .070)),
    },
}
OMEGAS = tuple(next(iter(_SWEEP.values())))          # the printed omega grid (0.75 .. 1.75), read off the sweep
SWEEP_SETTINGS = tuple((kind, p) for kind, p, _ in _SWEEP)
assert all(tuple(by_omega) == OMEGAS for by_omega in _SWEEP.values())
assert OMEGAS == ExperimentConfig.omegas, "config's omega grid must be the paper's"

GUIDANCE_FULL = PaperTable("guidance_full", "tab:Hyperparameters_2", "App. D.2",
                           "Auto-guidance sweep: weak model x omega, and CFG", F, (
    REAL_FILT,
    *(_r(f"{label}, ω {omega:.2f}", guidance_key(kind, p, omega), F, *cells)
      for (kind, p, label), by_omega in _SWEEP.items() for omega, cells in by_omega.items()),
    _r("CFG, ω 6.5", CFG_KEY, F, (.457, .004), (.656, .004), (.737, .004), (.133, .023), (3.088, .012),
       (9.285, .072), (2.523, .070)),
), extra_family="guidance")

_LAMBDA = {
    0.1: ((.474, .003), (.668, .003), (.764, .003), (.084, .012), (3.089, .010), (9.527, .071), (2.576, .071)),
    0.3: ((.466, .003), (.657, .003), (.752, .002), (.143, .024), (3.169, .010), (9.532, .071), (2.453, .018)),
    0.5: ((.469, .003), (.645, .003), (.745, .002), (.186, .024), (3.280, .010), (9.810, .071), (2.456, .018)),
    0.7: ((.452, .003), (.647, .003), (.743, .002), (.237, .024), (3.311, .010), (9.314, .071), (2.412, .018)),
    0.9: ((.443, .003), (.632, .003), (.734, .003), (.294, .012), (3.324, .010), (9.277, .071), (2.427, .018)),
    1: ((.433, .003), (.638, .003), (.732, .003), (.427, .024), (3.322, .010), (9.212, .071), (2.563, .018)),
    50: ((.345, .003), (.525, .003), (.635, .003), (1.438, .024), (3.997, .010), (8.653, .071), (2.672, .018)),
    100: ((.310, .003), (.474, .003), (.600, .003), (2.500, .012), (4.275, .010), (8.731, .071), (2.654, .018)),
    200: ((.159, .003), (.278, .003), (.369, .003), (8.676, .012), (5.660, .010), (7.369, .071), (2.684, .018)),
    300: ((.039, .003), (.058, .003), (.099, .003), (14.676, .012), (7.320, .010), (5.832, .071), (2.953, .018)),
}
LAMBDA_DASH = PaperTable("lambda_dash", "tab:Hyperparameters_1", "App. D.1", "DASH weight λ_DASH", F, (
    REAL_FILT, *(_r(f"λ = {lam:g}", lambda_key(lam), F, *cells) for lam, cells in _LAMBDA.items()),
), extra_family="lambda_dash")

LOSS = PaperTable("loss", "tab:comparison_loss", "App. D.3", "Alignment loss", F, (
    REAL_FILT,
    _r("infoNCE loss", "loss:infonce", F, (.458, .003), (.642, .003), (.746, .003), (1.773, .012), (3.131, .010),
       (9.583, .071), (2.632, .071)),
    _r("Token-wise Margin Loss", "loss:token", F, (.473, .003), (.665, .003), (.756, .003), (.096, .012),
       (3.102, .010), (9.534, .071), (2.535, .071)),
    _r("DASH Loss", "loss:dash", F, (.474, .003), (.668, .003), (.762, .003), (.084, .012), (3.089, .010),
       (9.527, .071), (2.576, .071)),
))

METRIC_TABLES = (COMPARISON, FUSION, FUSION_FULL, COMPONENTS, COMPONENTS_FULL, VIDEO_ENCODERS,
                 VIDEO_ENCODERS_FULL, GUIDANCE, GUIDANCE_FULL, LAMBDA_DASH, LOSS)

# App. D.8 (tab:params): (module, component, count as printed, parameters)
PARAMS = (
    ("pretrainVisionTransformerEncoder", "VisionTransformer", "953 M", 953e6),
    ("text_encoder", "MldTextEncoder", "427 M", 427e6),
    ("vae", "MldVae", "18.8 M", 18.8e6),
    ("denoiser", "MldDenoiser", "21.6 M", 21.6e6),
    ("t2m_textencoder", "TextEncoderBiGRUCo", "4.1 M", 4.1e6),
    ("t2m_moveencoder", "MovementConvEncoder", "1.8 M", 1.8e6),
    ("t2m_motionencoder", "MotionEncoderBiGRUCo", "15.7 M", 15.7e6),
)
PARAMS_TEXT = {"trainable": 21.6e6, "frozen": 1.4e9}   # App. D "Model Parameter Statistics" prose

# App. D.7 "Inference Time"; poses per second from the caption of the figure in App. B.1
INFERENCE = {"aits_s": 0.092, "poses_per_s": 199.61, "gflops": 7960.0, "gmacs": 7932.0,
             "device": "1x NVIDIA A100 80GB"}

PAPER_NOTES: dict[str, list[str]] = {
    "comparison": [
        "FID interval ±.024 is printed for 10 of the 15 rows (T2M, MDM, Fg-T2M, MotionDiffuse, MotionGPT, "
        "CrossDiff, MoMask, Our†, Our, and Baseline-filtering); ±.071 recurs for Diversity and MM: the intervals "
        "look copied rather than measured.",
        "Our's FID is printed '0.179^{\\pm 0.024}', every other interval as '.xxx'.",
        "Real Diversity is 9.503 ±.000 here, ±.065 in App. D.6; Real-filtering Diversity ±.002 here, "
        "±.081 in App. D.6.",
        "Baseline ± values differ from App. D.6 (FID ±.013 vs ±.024, Diversity ±.082 vs ±.071, MM ±.079 "
        "vs ±.018).",
        "Top-1 0.492 is shared by Fg-T2M, MotionGPT and Our†; MotionGPT and Our† are marked third-best, "
        "Fg-T2M is not.",
        "The filtered rows are scored against a different (filtered) test set: compare them with Real-filtering, "
        "not with Real (Real-filtering R@3 0.772 is below unfiltered Our 0.795).",
    ],
    "fusion": [
        "'+ Conv' has FID interval ±.024, the other rows ±.012.",
        "Rows are cumulative (Add, + DMM, + FFT, + Identity, + Conv = DUET), as the last block of App. D.4.",
    ],
    "fusion_full": [
        "The 'Concat' row is printed 4 times, 'Element-Wise Addition' 3 times and 'Add + DMM' twice with "
        "identical numbers; each is kept once here.",
        "Two rows are the recipe Add + DMM + FFT by the caption's indentation rule, with different numbers: "
        "the second block's 2em '+ FFT' (FID 0.254) and the last block's '+ FFT' (FID 0.163, also in Tab. 2); "
        "we map our add+dmm+fft to the latter and keep the former as a paper-only row.",
        "'Add + FFT' (first Add block) has FID 0.204 and MM Dist 3.256, the same as 'Add + DMM'.",
        "The '+ DMM' under 'Hadamard + FFT' is indented 2em: the recipe is Hadamard + FFT + DMM (named "
        "hadamard+fft+dmm, as in models/fusion.py).",
        "Diversity interval is ±.017 in the Element-Wise Addition rows and ±.071 everywhere else.",
        "'Concat' equals App. D.6's '+ Video' in all 14 numbers: the '+ Video' step uses concat fusion.",
        "'Concat + Cross-Attn' has the best MM (3.276, bold), while its FID (0.707) is the worst of the table.",
    ],
    "components": [
        "Baseline FID interval is ±.024 here but ±.013 in Tab. 1 and Tab. 4.",
        "The text says filtering already yields notable gains, but R@3 falls (0.772 -> 0.734); only FID and "
        "MM Dist improve (and the Real R@3 falls as well, 0.797 -> 0.772, on the filtered test set).",
    ],
    "components_full": [
        "± values differ from Tab. 1 for the same rows: Real Diversity ±.065 (Tab. 1: ±.000), Real-filtering "
        "Diversity ±.081 (Tab. 1: ±.002), Baseline FID ±.024 / Diversity ±.071 / MM ±.018 (Tab. 1: ±.013 / "
        "±.082 / ±.079).",
    ],
    "video_encoders": [
        "'ViT-G (fine-tuned)' equals Tab. 1's 'Our' (unfiltered data), while fusion and components are on the "
        "filtered data.",
    ],
    "video_encoders_full": [
        "'fine-turing' is the paper's spelling (fine-tuning).",
        "The distilled ViT-B is close to ViT-G in FID (0.182 vs 0.179) but not in R@3 (0.782 ±.003 vs "
        "0.795 ±.003) nor MM Dist (3.178 vs 3.154, ±.010 each).",
    ],
    "guidance": [
        "The noise rows are labelled ε1 5% and ε1 10%; the text defines ε1 and ε2 for the two noise levels.",
        "The two tables (this one and App. D.2) share the LaTeX label tab:Hyperparameters_2.",
    ],
    "guidance_full": [
        "The 10% noise block is labelled ε1 (should be ε2).",
        "D1 5% at ω 1.00 and ω 1.75 share Top-1, Top-2, MM Dist, Diversity and their intervals "
        "(0.469 ±.004, 0.657 ±.004, 3.082 ±.009, 9.355 ±.069); only R@3, FID and MM differ.",
        "The text calls dropout 'more stable' across ω, but by FID the D2 10% curve has the largest range of "
        "all four (0.102 .. 0.323); see the claim 'dropout is more stable than noise'.",
        "The CFG row's Diversity 9.285 and MM 2.523 equal those of ε 10% ω 1.25.",
        "D1 5% ω 1.25 equals Our-filtering of Tab. 1 in all 14 numbers.",
    ],
    "lambda_dash": [
        "λ = 0.1 equals Our-filtering of Tab. 1; the sweep jumps from 1 to 50 with no value in between.",
    ],
    "loss": [
        "DASH Loss R@3 is 0.762 here but 0.764 for the same model elsewhere (Tab. 1 Our-filtering, Tab. 3, "
        "D.1 λ 0.1, D.2 D1 ω 1.25), whose other 13 numbers are identical.",
        "The text says DASH improves 'across all key metrics', but InfoNCE has the higher MM (2.632 vs 2.576).",
        "The text calls the token-only loss 'cosine loss'; the table calls it 'Token-wise Margin Loss'.",
    ],
    "params": [
        "The caption mentions a 'Trainable params' column that the table does not have.",
        "The text says only 21.6M parameters are trainable (the denoiser), but the VAE (18.8 M) is trained too "
        "(in its own stage).",
        "The three T2M evaluator modules add up to 21.6 M (4.1 + 1.8 + 15.7), the same count as the denoiser.",
        "text_encoder 427 M is about the size of the whole CLIP ViT-L/14 (vision + text towers, ~428 M); its "
        "text tower alone, which MLD uses, is ~123 M, so the count likely includes the unused vision tower.",
    ],
    "inference": [
        "7960 GFLOPs vs 7932 GMACs: one multiply-accumulate is usually counted as 2 FLOPs, so the two cannot "
        "both hold for the same pass.",
        "0.092 s per sample at 199.61 poses/s is 18.4 poses per sample, far below an average HumanML3D motion "
        "(7.1 s x 20 fps = 142 poses); the two numbers likely count different things (batching).",
        "'AITS ... range from approximately 0.092 seconds' gives one number for a range.",
    ],
}


def table(name: str) -> PaperTable:
    """The paper table called `name` (see METRIC_TABLES)."""
    for t in METRIC_TABLES:
        if t.name == name:
            return t
    raise ValueError(f"no paper table {name!r}; expected one of: {', '.join(t.name for t in METRIC_TABLES)}")
