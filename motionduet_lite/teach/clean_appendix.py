"""The numbers of docs/findings.md's appendix on the cleaning geometry, generated from the committed lite files.

    python -m motionduet_lite.teach.clean_appendix      # rewrites the blocks between <!-- generated:NAME --> markers

Notebook 03 teaches the cleaning rules on one frame and their grades; the study behind them (lift over chance,
anomalies aimed at each rule, the readings side by side, MediaPipe on side and back views, the control for
"filtering helps") lives in that appendix. Every table and sentence here is computed from
results/lite/clean/metrics.json (the lite cleaning run), results/lite/clean/study.json
(`motionduet-lite study clean_rules --profile lite`), results/lite/clean/train_filtered.txt and, once trained,
results/lite/filter_control/control.json; tests/test_clean_appendix.py checks that the document is current.
"""
from __future__ import annotations

import json
from pathlib import Path

from .. import config, paths
from ..repro import report
from ..repro.runs import RANDOM_DROP, grid
from ..studies import clean_rules as ST
from ..studies import filter_control as control

FINDINGS = paths.REPO_ROOT / "docs" / "findings.md"
METRICS = paths.REPO_ROOT / "results" / "lite" / "clean" / "metrics.json"
BLOCKS = ("clean_lift", "clean_study", "clean_grades", "clean_readings", "clean_mediapipe", "clean_control",
          "clean_takeaway")
GRADED = {"head_turn": "backface:corrected", "head_pitch": "head:ears", "toe_raise": "foot_knee",
          "knee_flip": "foot_knee"}                    # the targeted kinds graded by magnitude, and the rule each aims at
TARGETED = list(GRADED) + ["lr_swap_torso", "lr_swap_legs", "lr_swap_all", "back_view"]


def _load(path: Path) -> dict:
    return json.loads(Path(path).read_text())


def verdict(x: dict) -> str:
    """Chance, above or below it, from a lift's 95 % interval."""
    if x["lift"] != x["lift"]:
        return "no rejections"
    return "chance" if x["lo"] <= 1 <= x["hi"] else "above chance" if x["lo"] > 1 else "below chance"


def _fv(x) -> str:
    return "not in the set" if x is None else f"{x['rejected']}/{x['n']}, lift {ST.fmt_lift(x)}, {verdict(x)}"


def lift_block(metrics: dict) -> str:
    return ("**The committed lite run** (`results/lite/clean/metrics.json`), every rule, default reading\n\n"
            + ST.lift_rows_table(ST.lift_from_metrics(metrics)) + "\n")


def study_block(S: dict) -> str:
    return (f"**Lite study**: {S['clips']} clips from {S['bases']} base clips with anomalies and "
            f"{S['extra_clean']} more clean ones (seed {S['seed']}); a video is rejected with "
            f"{S['needed_invalid_frames']} or more of {S['n_sample_frames']} frames invalid. Window x rho ceiling "
            f"from 4000 simulated windows: **{S['ceiling_sim']:.2f}**.\n\n**Visibility, by construction**\n\n"
            + ST.visibility_table() + "\n\n"
            "**Skinned-mesh landmarks, south camera: rejected / n and lift [95 %] per kind and rule** "
            "(v = visible, nv = not visible by construction)\n\n" + ST.kind_table(S, "skinned") + "\n")


def grades_block(S: dict) -> str:
    rows = "\n".join(f"| {r['kind']} | {r['grade']} | {r['clips']} | {r['backface_corrected']:.1f} | "
                     f"{r['backface_camera']:.1f} | {r['head_literal']:.1f} | {r['head_ears']:.1f} | "
                     f"{r['foot_knee_min']:.1f} |" for r in S["angles"])
    return ("**What a graded anomaly does to what the rule measures** (median angle over the sampled frames, "
            "whole-clip grades, skinned landmarks)\n\n| kind | grade | clips | back-face corrected | camera | "
            "head literal | head ears | foot-knee (min side) |\n|---|---|---|---|---|---|---|---|\n" + rows + "\n\n"
            "**Combined rule (corrected reading) per targeted grade and scope: recall beside its ceiling**\n\n"
            + ST.grade_table(S, "skinned", "combined:corrected", kinds=TARGETED) + "\n")


def readings_block(S: dict) -> str:
    return "\n\n".join(f"**{source} landmarks**\n\n" + ST.readings_table(S, source)
                       for source in ("skinned", "projected")) + "\n"


def mediapipe_block(S: dict) -> str:
    out = "**MediaPipe, combined rule, corrected reading**\n\n" + ST.mediapipe_table(S)
    if "mediapipe:views" in S["sources"]:
        out += ("\n\n**Clean clips seen from the side / the back, against the same clips from the front**\n\n"
                + ST.grade_table(S, "mediapipe:views", "combined:corrected", kinds=["back_view"]) + "\n\n"
                + ST.grade_table(S, "mediapipe:views", "combined:camera", kinds=["back_view"]) + "\n\n"
                f"MediaPipe: {S['mediapipe']['seconds_per_frame']:.3f} s per frame; {S['mediapipe']['clips']} clips.")
    return out + "\n"


def control_block(fc: dict, ctl: dict | None, runs: list) -> str:
    lines = [f"The lite filter removes {fc['removed']} of {fc['train']} training clips ("
             + ", ".join(f"{k} {v}" for k, v in fc["removed_by_type"].items())
             + f"; precision of the removal {fc['precision_of_removal']:.2f}), keeping {fc['anomalous_kept']} of "
             f"{fc['anomalous']} anomalous ones; a random drop of as many (drop seed 0) removes "
             + ", ".join(f"{k} {v}" for k, v in fc["random_drop_by_type"].items()) + ".", "",
             "Control runs in the lite grid: " + ", ".join(f"`{r.name}` ({r.split}, seed {r.seed})" for r in runs)
             + ".", ""]
    if ctl is None:
        lines.append("The control is not trained yet (`results/lite/filter_control/control.json` does not exist; "
                     "`motionduet-lite study filter_control` trains the arms and writes it), so \"filtering helps\" "
                     "is untested.")
        return "\n".join(lines) + "\n"
    lines += ["The committed control (`results/lite/filter_control/control.json`, written by `motionduet-lite study "
              "filter_control`):", ""]
    for arm, seeds in ctl["rows"].items():
        lines.append(f"* `{arm}` FID by training seed: " + ", ".join(f"{s}: {v['FID']:.2f}" for s, v in seeds.items())
                     + "; MM Dist: " + ", ".join(f"{v['MM_Dist']:.2f}" for v in seeds.values()))
    for name in ("against_random_drop", "against_unfiltered"):
        o = ctl[name]
        lines.append(f"* Filtering helps, {name.replace('_', ' ')}: **{o['verdict']}**"
                     + "".join(f"; {c['metric']}: {c['text']}" for c in o.get("comparisons", [])))
    return "\n".join(lines) + "\n"


def takeaway_block(S: dict, metrics: dict, fc: dict, ctl: dict | None) -> str:
    sk = S["sources"]["skinned"]
    g = lambda src, rule, kind, grade, scope="clip": next(
        (x for x in S["sources"][src][rule]["grades"] if x["kind"] == kind and x["grade"] == grade and x["scope"] == scope),
        None)
    kd = lambda rule, kind: sk[rule]["kinds"].get(kind)
    c = lambda rule: sk[rule]["clean"]
    ang = {(r["kind"], r["grade"]): r for r in S["angles"]}
    lm = {(r["source"], r["rule"], r["type"]): r for r in ST.lift_from_metrics(metrics)}
    lines = ["**About the paper's rules** (lite study, skinned-mesh landmarks, south camera; rejected / n, lift [95 %])",
             ""]
    lines.append(f"* As written, back-face rejects {c('backface:literal')['rejected']}/{c('backface:literal')['n']} clean "
                 f"clips and the nose-based head rule {c('head:literal')['rejected']}/{c('head:literal')['n']}; corrected: "
                 f"{c('backface:corrected')['rejected']} and {c('head:ears')['rejected']} (ears).")
    lines.append("* A head turned about the neck measures (median back-face, corrected) "
                 + ", ".join(f"{gr}° -> {ang[('head_turn', gr)]['backface_corrected']:.0f}°" for gr in ("30", "45", "60", "90"))
                 + ": the skeleton carries the turn only through the head bone's forward lean. Rejected: 45° "
                 f"{_fv(g('skinned', 'backface:corrected', 'head_turn', '45'))}; "
                 f"90° {_fv(g('skinned', 'backface:corrected', 'head_turn', '90'))}.")
    lines.append(f"* Head pitched down 45°, head rule (ears): {_fv(g('skinned', 'head:ears', 'head_pitch', '45'))}; toe "
                 f"raised 60°, foot-knee: {_fv(g('skinned', 'foot_knee', 'toe_raise', '60'))}; knee bent back 40° with "
                 f"the foot following: {_fv(g('skinned', 'foot_knee', 'knee_flip', '40'))} (whole clip).")
    lines.append(f"* Foot-knee on the generator's twisted foot: {_fv(kd('foot_knee', 'twisted_foot'))}; on its twisted "
                 f"knee: {_fv(kd('foot_knee', 'twisted_knee'))}. Its 180° upper bound can never be exceeded.")
    lines.append(f"* A back view, combined rule (corrected): {_fv(kd('combined:corrected', 'back_view'))}; 3D landmarks "
                 f"are rotation-invariant. The camera reading: {_fv(kd('backface:camera', 'back_view'))}, at the price "
                 f"of {c('backface:camera')['rejected']}/{c('backface:camera')['n']} clean front-camera clips rejected.")
    lines.append(f"* Left/right-swapped torso landmarks, back-face (corrected): {_fv(kd('backface:corrected', 'lr_swap_torso'))}.")
    if "mediapipe:north" in S["sources"]:
        fl = S["mediapipe"]["lr_flips"]
        views = S["mediapipe"]["views"]
        mp = {v: S["sources"][f"mediapipe:{v}"]["combined:corrected"]["clean"] for v in views}
        lines.append("* MediaPipe exchanges left and right in "
                     + ", ".join(f"{fl[v]['left_right_exchanged']}/{fl[v]['detected_frames']} {v}" for v in views)
                     + " detected frames (with its nose on the other side too, i.e. taking the body to face the other "
                     "way: " + ", ".join(f"{fl[v]['seen_from_the_other_side']} {v}" for v in views)
                     + "); the combined rule rejects clean clips "
                     + ", ".join(f"{mp[v]['rejected']}/{mp[v]['n']} ({v})" for v in views) + ".")
    lines += ["", "**About the test**", ""]
    pooled = sk["combined:corrected"]["pooled"]
    bv0 = sk["combined:corrected"]["kinds"]["back_view"]     # 3D readings: the base clips' own front-view angles
    ref = c("combined:corrected")
    lines.append(f"* Kinds the combined rule cannot see by construction, pooled: {_fv(pooled[ST.NV])}; kinds it can "
                 f"see: {_fv(pooled[ST.V])}. Every kind is built on the same {S['bases']} base clips, whose own clean "
                 f"rejection rate (their back views, which the 3D readings see exactly as the front: "
                 f"{bv0['rejected']}/{bv0['n']}) differs by chance from the {ref['n']}-clip clean reference "
                 f"({ref['rejected']}/{ref['n']}); clips sharing a base are not independent, so the intervals are "
                 "narrower than they should be.")
    lines.append(f"* Windows and rho cap recall: a perfect per-frame detector can reject only {S['ceiling_sim']:.2f} of "
                 "windowed clips (4000 simulated windows).")
    pj, dq = lm[("projected", "combined", "skinning_error")], lm[("skinned", "combined", "data_quality")]
    lines.append(f"* Lite run: skeleton landmarks (blind to the skin by construction) on skinning errors: "
                 f"{pj['rejected']}/{pj['n']} against {pj['clean_rejected']}/{pj['clean_n']} clean, lift "
                 f"{ST.fmt_lift(pj)}; skinned landmarks on data-quality anomalies: lift {ST.fmt_lift(dq)}, {verdict(dq)}.")
    if ("mediapipe", "combined", "all") in lm:
        mp_ = lm[("mediapipe", "combined", "all")]
        lines.append(f"* MediaPipe's precision {mp_['precision']:.2f} on its subset rests on a {mp_['base_rate']:.2f} "
                     f"base rate: {mp_['rejected']}/{mp_['n']} anomalous against {mp_['clean_rejected']}/"
                     f"{mp_['clean_n']} clean rejected, lift {ST.fmt_lift(mp_)}, {verdict(mp_)}.")
    fk = lm[("skinned", "foot_knee", "all")]
    lines.append(f"* Foot-knee's precision {fk['precision']:.2f} rests on {fk['rejected']} rejections of {fk['n']} "
                 "anomalous clips.")
    removal = (f"* The lite filter removes {fc['removed']} of {fc['train']} training clips, "
               f"{fc['removed_by_type']['clean']} of them clean (precision {fc['precision_of_removal']:.2f}), and keeps "
               f"{fc['anomalous_kept']} of {fc['anomalous']} anomalous ones: ")
    if ctl is None:
        lines.append(removal + "\"filtering helps\" is untested until the random-drop control runs are trained "
                     "beside baseline_filtered.")
    else:
        lines.append(removal + "against a random drop of as many clips, \"filtering helps\" is "
                     f"*{ctl['against_random_drop']['verdict']}*, and against the unfiltered baseline "
                     f"*{ctl['against_unfiltered']['verdict']}* (`results/lite/filter_control/control.json`).")
    return "\n".join(lines) + "\n"


def blocks() -> dict[str, str]:
    """Every generated block of the appendix, from the committed lite files."""
    metrics, S = _load(METRICS), _load(ST.default_out("lite"))
    fc = ST.filter_composition("lite")
    ctl_path = control.FOLDER / "control.json"
    ctl = _load(ctl_path) if ctl_path.is_file() else None
    runs = [r for r in grid(config.load("lite")) if r.split.startswith(RANDOM_DROP) or r.name.startswith("baseline_filtered")]
    return {"clean_lift": lift_block(metrics), "clean_study": study_block(S), "clean_grades": grades_block(S),
            "clean_readings": readings_block(S), "clean_mediapipe": mediapipe_block(S),
            "clean_control": control_block(fc, ctl, runs), "clean_takeaway": takeaway_block(S, metrics, fc, ctl)}


def main() -> int:
    done = report.update_readme(FINDINGS, blocks())
    print(f"{FINDINGS}: rewrote {', '.join(done) or 'nothing (no markers)'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
