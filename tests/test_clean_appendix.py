"""docs/findings.md's appendix on the cleaning geometry holds the numbers the committed lite files give, and
notebook 03 links to it."""
import json
from pathlib import Path

from motionduet_lite.repro import report
from motionduet_lite.teach import clean_appendix as A

REPO = Path(__file__).resolve().parent.parent


def test_appendix_blocks_are_the_generated_ones():
    blocks = A.blocks()
    assert set(blocks) == set(A.BLOCKS)
    text = A.FINDINGS.read_text()
    assert "## Appendix: cleaning-geometry studies" in text
    assert report.stale_blocks(A.FINDINGS, blocks) == [], \
        "docs/findings.md is stale: run `python -m motionduet_lite.teach.clean_appendix`"


def test_takeaway_reads_the_committed_study():
    S = json.loads((REPO / "results" / "lite" / "clean" / "study.json").read_text())
    metrics = json.loads(A.METRICS.read_text())
    lit = S["sources"]["skinned"]["backface:literal"]["clean"]
    body = A.takeaway_block(S, metrics, A.ST.filter_composition("lite"), None)
    assert f"back-face rejects {lit['rejected']}/{lit['n']} clean clips" in body
    assert "untested until the random-drop control runs are trained" in body       # no control: said so


def test_notebook_03_links_the_appendix():
    nb = json.loads((REPO / "notebooks" / "03_cleaning_geometry.ipynb").read_text())
    first = "".join(nb["cells"][0]["source"])
    assert "../docs/findings.md#appendix-cleaning-geometry-studies" in first
