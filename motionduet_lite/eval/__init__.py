"""Evaluation per the T2M protocol (docs/paper_notes.md#protocol): the text-motion evaluator and the metrics.

The paper's metrics (App. A), nothing else: the tables, the claims and the reports built on them live in repro/.

    evaluator.py  T2M architecture (official checkpoint layout), contrastive loss, save/load
    training.py   movement autoencoder pretraining + contrastive training, then freeze
    words.py      word vectors (MiniLM input embeddings) and T2M's POS one-hots for captions
    metrics.py    R-precision, MM-Dist, FID, Diversity, MultiModality (numpy)
    protocol.py   generators x replications over a test loader -> JSON-able results with a "Real" row
    stats.py      intervals (Student-t over replications and training seeds; T2M's printed formula), paired
                  differences, effect sizes

Modules are imported on use (`from motionduet_lite.eval import metrics`), so importing the package is cheap.
"""
