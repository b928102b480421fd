"""The findings of removed studies, in the words the README quotes, from the JSON they left in results/.

A study whose conclusion is recorded and that nothing reruns is removed (docs/studies.md keeps what it measured,
its last command and what it found); its committed JSON stays, and the sentence the README quotes from it stays
here so that tests/test_readme_numbers.py still checks the README against that JSON. Not a study: nothing here
runs or writes anything. (The VAE study keeps the sentences of its removed steps beside its own, in vae.py.)

    seed_grid_sentence   results/lite/seed_grid.json: what the training-seed grid cost and covers
"""
from __future__ import annotations


def seed_grid_sentence(d: dict) -> str:
    """The README's account of the seed grid (the denoisers stage with exp.seeds=1,2,3,4 exp.seed_runs=claims):
    replicas, rows and other runs trained, wall hours, training and evaluation core-hours, the CPU."""
    return (f"This run's seed grid trained {d['replicas']} replicas (seeds {d['seeds'].replace(',', ', ')} of "
            f"{len(d['rows_with_replicas'])} rows) and {len(d['other_runs'])} other runs in "
            f"{d['wall_s'] / 3600:.2f} h on 2 cores ({d['cpu']}; {d['train_s'] / 3600:.2f} core-hours of training and "
            f"{d['eval_s'] / 3600:.2f} of evaluation, `results/lite/seed_grid.json`).")
