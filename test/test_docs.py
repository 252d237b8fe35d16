"""The README stays on one screen, and every relative link of README.md and docs/*.md leads
somewhere: to a file that exists and, with an anchor, to a heading of that file."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from conftest import REPO

README_MAX_LINES = 80
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
LINK = re.compile(r"!?\[[^\]\n]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^```.*?^```", re.S | re.M)
CODE_SPAN = re.compile(r"`[^`\n]*`")


def prose(text: str) -> str:
    """The text without fenced blocks, indented blocks and code spans (where brackets and
    parentheses are code, not links)."""
    text = FENCE.sub("", text)
    text = "\n".join(line for line in text.splitlines() if not line.startswith("    "))
    return CODE_SPAN.sub("", text)


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, code marks and punctuation dropped, spaces as
    hyphens."""
    words = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return words.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """Every heading's anchor in a page; a repeated heading gets -1, -2 ... as on GitHub."""
    seen: dict[str, int] = {}
    for line in FENCE.sub("", page.read_text()).splitlines():
        match = re.match(r"#{1,6} (.+)", line)
        if match:
            base = slug(match.group(1))
            count = seen.get(base, 0)
            seen[base] = count + 1
            if count:
                seen[f"{base}-{count}"] = 1
    return set(seen)


def relative_links(page: Path) -> list[str]:
    return [target for target in LINK.findall(prose(page.read_text()))
            if not re.match(r"[a-z]+:", target)]


def test_readme_fits_on_one_screen() -> None:
    lines = (REPO / "README.md").read_text().splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines"


def test_every_docs_page_is_linked_from_the_readme() -> None:
    linked = {(REPO / target).resolve() for target in relative_links(REPO / "README.md")}
    assert {page.resolve() for page in PAGES[1:]} <= linked


@pytest.mark.parametrize("page", PAGES, ids=[p.relative_to(REPO).as_posix() for p in PAGES])
def test_relative_links_resolve(page: Path) -> None:
    broken = []
    for target in relative_links(page):
        path, _, anchor = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        if not file.exists():
            broken.append(f"{target}: no such file")
        elif anchor and (file.suffix != ".md" or anchor not in anchors(file)):
            broken.append(f"{target}: no heading with that anchor")
    assert not broken, broken


def test_the_link_check_sees_links(tmp_path: Path) -> None:
    """The check itself: it finds the README's links, skips code, and slugs as GitHub does."""
    assert "docs/testing.md" in relative_links(REPO / "README.md")
    page = tmp_path / "page.md"
    page.write_text("# A\n\n## B c\n\n```\n# not a heading\n```\n\n## B c\n\n"
                    "[x](#b-c-1) [y](other.md)\n")
    assert anchors(page) == {"a", "b-c", "b-c-1"}
    assert relative_links(page) == ["#b-c-1", "other.md"]
    assert prose("see `[a](b)` and\n\n    [c](d)\n") == "see  and\n"
    assert slug("The monitor's update cost") == "the-monitors-update-cost"
    assert slug("What moved in 0.2") == "what-moved-in-02"
    assert slug("The recorder and `bearing-ros log`") == "the-recorder-and-bearing-ros-log"


def test_the_layout_page_names_every_module() -> None:
    """docs/layout.md says where every module is: each by its path, or its folder by a row of
    its own (a subpackage described as a whole)."""
    page = (REPO / "docs" / "layout.md").read_text()
    missing = []
    for path in sorted((REPO / "bearing_ros").rglob("*.py")):
        rel = path.relative_to(REPO)
        if path.name == "__init__.py" or f"`{rel.as_posix()}`" in page:
            continue
        if rel.parent.as_posix() != "bearing_ros" and f"`{rel.parent.as_posix()}/`" in page:
            continue
        missing.append(rel.as_posix())
    assert not missing, f"docs/layout.md does not name {missing}"
