"""Every tutorial runs as written: its Python blocks, top to bottom, in a fresh folder."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

TUTORIALS = Path(__file__).resolve().parents[3] / "docs" / "tutorials"
PAGES = sorted(p.name for p in TUTORIALS.glob("*.md") if p.name != "index.md")
PYTHON_BLOCK = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)


def test_every_tutorial_is_listed_and_found() -> None:
    index = (TUTORIALS / "index.md").read_text()
    assert (
        sorted(["gymnasium-and-sb3.md", "train-and-evaluate.md", "own-selector.md", "adr-config.md"]) == PAGES
    )
    for page in PAGES:
        assert f"({page})" in index, page


@pytest.mark.parametrize("page", PAGES)
def test_tutorial_runs(page: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocks = PYTHON_BLOCK.findall((TUTORIALS / page).read_text())
    assert blocks, f"{page} has no Python block"
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {"__name__": f"tutorial_{page.removesuffix('.md')}"}
    for number, block in enumerate(blocks, 1):
        code = compile(block, f"{page}, block {number}", "exec")
        exec(code, namespace)
