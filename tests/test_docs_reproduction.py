"""docs/REPRODUCTION.md quotes what validation/reproduction.py wrote, and every figure in it
names the command that regenerates it (issue 7)."""

import re
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"


def _tables(text: str) -> list[str]:
    """The Markdown tables of a text: runs of lines starting with '|', stripped of indentation."""
    tables, current = [], []
    for line in text.splitlines() + [""]:
        stripped = line.strip()
        if stripped.startswith("|"):
            current.append(stripped)
        elif current:
            tables.append("\n".join(current))
            current = []
    return tables


def test_every_generated_table_is_quoted_verbatim():
    generated = _tables((DOCS / "data" / "repro_tables.md").read_text())
    assert len(generated) >= 10
    document = "\n".join(line.strip() for line in (DOCS / "REPRODUCTION.md").read_text().splitlines())
    stale = [t.splitlines()[-1][:70] for t in generated if t not in document]
    assert not stale, f"tables of docs/data/repro_tables.md not in REPRODUCTION.md: {stale}"


def test_every_figure_exists_and_names_its_command():
    lines = (DOCS / "REPRODUCTION.md").read_text().splitlines()
    figures = [(i, m.group(1)) for i, line in enumerate(lines)
               if (m := re.match(r"!\[[^\]]*\]\(([^)]+)\)", line.strip()))]
    assert len(figures) >= 7
    for i, path in figures:
        assert (DOCS / path).is_file(), path
        following = " ".join(lines[i + 1:i + 4])
        assert "Regenerate: `" in following and "validation/reproduction.py" in following, path
