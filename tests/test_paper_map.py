"""The paper map (docs/teaching.md: section, equation, table per notebook and module) agrees with code and notebooks.

Each row's references must be cited by its notebook's title cell or by one of its modules' docstrings; a
section or equation that a notebook's title line or a module's first docstring line cites must be in its row.
"""
import ast
import json
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
# appendix letters as the paper's LaTeX numbers them (docs/paper_notes.md#paper-map), and their titles
APPENDIX = {"A": "Evaluation Metrics and Datasets", "B": "Qualitative Experiment",
            "C": "Automated Video Data Cleaning", "D": "Additional Experiments", "E": "Video Motion Dataset",
            "E.1": "Overview of the HumanML3D Dataset", "E.2": "HumanML3D Visualization",
            "E.3": "Anomaly Data Analysis"}
NUM_LIST = r"\d+(?:\s*[-–]\s*\d+)?(?:\s*(?:,|and)\s*\d+(?:\s*[-–]\s*\d+)?)*"


def _expand(numbers: str) -> list[int]:
    out = []
    for part in re.split(r"\s*(?:,|and)\s*", numbers.strip()):
        a, _, b = re.sub(r"\s", "", part).replace("–", "-").partition("-")
        out.extend(range(int(a), int(b or a) + 1))
    return out


def refs(text: str) -> set[str]:
    """'Sec. 3.2', 'Eq. 6', 'Tab. 5', 'App. C' references in a text (lists and ranges expanded)."""
    found = set()
    for m in re.finditer(r"Secs?\.\s*(\d+(?:\.\d+)*(?:\s*(?:,|and)\s*\d+(?:\.\d+)*)*)", text):
        found |= {f"Sec. {s}" for s in re.split(r"\s*(?:,|and)\s*", m.group(1))}
    for m in re.finditer(r"Eqs?\.\s*(" + NUM_LIST + ")", text):
        found |= {f"Eq. {n}" for n in _expand(m.group(1))}
    for m in re.finditer(r"(?<!App\. )Tabs?\.\s*(\d+)\b", text):
        found.add(f"Tab. {m.group(1)}")
    for m in re.finditer(r"App\.\s*(?:Tab\.\s*)?([A-E](?:\.\d)?)\b", text):
        found.add(f"App. {m.group(1)}")
    for key, title in APPENDIX.items():
        if f'"{title}"' in text:
            found.add(f"App. {key}")
    return found


def map_rows() -> list[dict]:
    text = (REPO / "docs" / "teaching.md").read_text()          # the paper map lives in the tutors' guide
    table = text.split("## The pipeline, paper section by section", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 3 or cells[0] in ("paper", "---"):
            continue
        notebooks = re.findall(r"`(\d\d_\w+)`", cells[1])
        modules = re.findall(r"`([\w/]+(?:\.py|/))`", cells[2])
        rows.append({"paper": cells[0], "refs": refs(cells[0]), "notebook": notebooks[0] if notebooks else None,
                     "modules": modules})
    return rows


def title_cell(notebook: str) -> str:
    nb = json.loads((REPO / "notebooks" / f"{notebook}.ipynb").read_text())
    return "".join(nb["cells"][0]["source"])


def docstring(module: str) -> str:
    path = REPO / "motionduet_lite" / (module + "__init__.py" if module.endswith("/") else module)
    return ast.get_docstring(ast.parse(path.read_text())) or ""


def test_map_parses_every_notebook():
    rows = map_rows()
    listed = {r["notebook"] for r in rows if r["notebook"]}
    assert listed == {p.stem for p in (REPO / "notebooks").glob("[0-9][0-9]_*.ipynb")}
    assert all(r["modules"] for r in rows)
    assert {"Sec. 3.2", "Eq. 6", "Eq. 10"} <= next(r["refs"] for r in rows if r["notebook"] == "05_duet")


@pytest.mark.parametrize("row", map_rows(), ids=lambda r: r["notebook"] or r["paper"][:20])
def test_row_agrees_with_its_notebook_and_modules(row):
    cited = set().union(*(refs(docstring(m)) for m in row["modules"]))
    if row["notebook"]:
        cell = title_cell(row["notebook"])
        cited |= refs(cell)
        title_line = cell.splitlines()[0]
        extra = {r for r in refs(title_line) if not r.startswith("App.")} - row["refs"]
        assert not extra, f"{row['notebook']} title cites {sorted(extra)}, the README map does not"
    missing = {r for r in row["refs"] if not any(c == r or c.startswith(r + ".") for c in cited)}
    assert not missing, f"README map row {row['paper']!r}: {sorted(missing)} not cited by its notebook or modules"


def test_module_first_lines_agree_with_the_map():
    rows = map_rows()
    for m in {m for r in rows for m in r["modules"]}:
        first = docstring(m).split("\n", 1)[0]
        in_rows = set().union(*(r["refs"] for r in rows if m in r["modules"]))
        extra = {r for r in refs(first) if r.startswith(("Sec.", "Eq."))} - in_rows
        assert not extra, f"{m} says {sorted(extra)} on its first line; no README map row of it does"


def test_refs_parser():
    assert refs("paper Sec. 3.1.2 and 3.3, Eqs. 2, 4, 5, 11–13; Tab. 5") == {
        "Sec. 3.1.2", "Sec. 3.3", "Eq. 2", "Eq. 4", "Eq. 5", "Eq. 11", "Eq. 12", "Eq. 13", "Tab. 5"}
    assert refs('App. Tab. D.4 and App. "Automated Video Data Cleaning"') == {"App. D.4", "App. C"}


def test_every_paper_notes_link_has_its_anchor():
    notes = (REPO / "docs" / "paper_notes.md").read_text()
    anchors = set(re.findall(r'<a id="([\w-]+)"></a>', notes))
    assert {"representation", "protocol", "paper-map", "inconsistencies"} <= anchors
    files = [REPO / "README.md", *REPO.glob("docs/*.md"), *REPO.glob("motionduet_lite/**/*.py"),
             *REPO.glob("notebooks/**/*.ipynb"), *REPO.glob("tests/*.py")]
    links = {(f.name, a) for f in files for a in re.findall(r"paper_notes\.md#([a-z0-9-]+)", f.read_text())}
    assert links, "no links into docs/paper_notes.md found"
    broken = sorted((f, a) for f, a in links if a not in anchors and a != "anchor")
    assert not broken, f"links to missing anchors of docs/paper_notes.md: {broken}"
