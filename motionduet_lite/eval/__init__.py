"""Evaluation per the T2M protocol (docs/paper_notes.md#protocol): the text-motion evaluator and the metrics.

The paper's metrics (App. A) and every table of its Sec. 4 and App. D, regenerated from result files.

    evaluator.py  T2M architecture (official checkpoint layout), contrastive loss, save/load
    training.py   movement autoencoder pretraining + contrastive training, then freeze
    words.py      word vectors (MiniLM input embeddings) and T2M's POS one-hots for captions
    metrics.py    R-precision, MM-Dist, FID, Diversity, MultiModality, intervals (numpy)
    protocol.py   generators x replications over a test loader -> JSON-able results with a "Real" row
    stats.py      Student-t intervals over replications and training seeds, paired differences, effect sizes
    claims.py     the paper's claims, judged on the interval of the difference (seeds where they exist)
    report.py     the README's generated blocks: claims headline, protocol differences
    attributes.py caption attributes (side, direction, turn, counts, ...) checked on joints; caption parser
    quality.py    the quality ladder: real, VAE reconstruction and models on one table (quality.json)

Modules are imported on use (`from motionduet_lite.eval import metrics`), so importing the package is cheap.
"""
