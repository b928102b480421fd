"""The README is a front door: short, in its order, with the two commands CI runs, and every file it links or
shows exists (the docs it sends readers to included)."""
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
README = REPO / "README.md"
DOCS = [README, *(REPO / "docs" / n for n in ("findings.md", "reproduce.md", "real_data.md", "teaching.md"))]
SECTIONS = ["What reproduced", "Quick start for students", "The course", "The method in one picture", "Profiles",
            "Reproducing the tables", "Two commands", "The real HumanML3D", "For tutors", "Layout",
            "Licence and citation"]


def test_readme_is_short_and_its_lines_are_short():
    lines = README.read_text().splitlines()
    assert len(lines) <= 220, f"README.md has {len(lines)} lines; keep it to about 200 (move detail to docs/)"
    long = [k for k, ln in enumerate(lines, 1) if len(ln) >= 200]
    assert not long, f"README.md lines of 200 characters or more: {long}"


def test_readme_sections_come_in_order():
    heads = [ln[3:].strip() for ln in README.read_text().splitlines() if ln.startswith("## ")]
    assert heads == SECTIONS


def test_the_two_commands_are_present_and_name_files_that_exist():
    text = README.read_text()
    for command in ("bash scripts/setup.sh && .venv/bin/motionduet-lite reproduce --profile lite",
                    "bash scripts/setup.sh && bash scripts/test.sh"):
        assert any(ln.strip() == command for ln in text.splitlines()), command
    assert (REPO / "scripts" / "setup.sh").is_file() and (REPO / "scripts" / "test.sh").is_file()
    assert "bash scripts/test.sh" in (REPO / ".ci" / "run").read_text()      # CI runs the README's test command
    assert "jupyter lab notebooks/00_quickstart.ipynb" in text


def _targets(doc: Path) -> list[str]:
    text = doc.read_text()
    links = re.findall(r"\]\(([^)\s]+)\)", text) + re.findall(r'<img [^>]*src="([^"]+)"', text)
    return [t.split("#", 1)[0] for t in links if not re.match(r"[a-z]+:", t) and not t.startswith("#")]


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_linked_file_and_image_exists(doc):
    missing = [t for t in _targets(doc) if t and not (doc.parent / t).exists()]
    assert not missing, f"{doc.relative_to(REPO)} links files that do not exist: {missing}"


def test_every_image_of_the_readme_exists():
    images = re.findall(r'<img [^>]*src="([^"]+)"', README.read_text())
    assert "figures/gallery.gif" in images
    assert len(images) >= 12                               # the animation and one key figure per notebook
    for src in images:
        assert (REPO / src).is_file(), src


def test_anchors_into_the_docs_exist():
    """Links to docs/<file>.md#anchor point at a heading of that file (GitHub's slugs)."""
    def slugs(path: Path) -> set[str]:
        out = set()
        for ln in path.read_text().splitlines():
            if ln.startswith("#"):
                s = ln.lstrip("#").strip().lower()
                out.add(re.sub(r"[^\w\- ]", "", s).replace(" ", "-"))
        return out | set(re.findall(r'<a id="([\w-]+)"></a>', path.read_text()))
    for doc in DOCS:
        for target, anchor in re.findall(r"\]\(([\w./]*\.md)#([\w-]+)\)", doc.read_text()):
            assert anchor in slugs(doc.parent / target), f"{doc.name}: {target}#{anchor}"
        for anchor in re.findall(r"\]\(#([\w-]+)\)", doc.read_text()):
            assert anchor in slugs(doc), f"{doc.name}: #{anchor}"
