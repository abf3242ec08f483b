"""Every relative link and image of the top-level Markdown files and docs/ points at a file of the repository."""
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", ROOT / "WORKSPACE.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def relative_links(text: str) -> list[str]:
  """The targets of ``[text](target)`` and ``![alt](target)`` that are not URLs."""
  return [t for t in LINK.findall(text) if not re.match(r"[a-z]+://|mailto:", t)]


def test_relative_links_are_found():
  text = "see [a](docs/x.md), ![b](../benchmarks/y.png), [c](https://e.org/z) and [d](docs/x.md#part)"
  assert relative_links(text) == ["docs/x.md", "../benchmarks/y.png", "docs/x.md"]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(page):
  missing = [t for t in relative_links(page.read_text()) if not (page.parent / t).exists()]
  assert not missing, f"{page.relative_to(ROOT)} links to missing files: {missing}"
