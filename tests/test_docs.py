"""The docs (issue 39): a short README and a docs/ tree whose links, anchors and images all resolve.

Every relative link and image path in README.md and docs/*.md must name a file or folder that
exists; a link `page.md#anchor` (or `#anchor` in the same page) must name a heading of that page,
by GitHub's slug rule.  Code blocks and inline code are not links.  The README stays at most 250
lines, and the topic table of docs/ros-interfaces.md is the one himos_core/ros/topics.py declares.
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README_MAX_LINES = 250

FENCE = re.compile(r"^\s*(```|~~~)")
INLINE_CODE = re.compile(r"`[^`\n]*`")
# [text](target) or ![alt](target "title"); the text may hold inline code and nested brackets
LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
HEADING = re.compile(r"^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$")


def pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def prose_lines(text: str) -> list[tuple[int, str]]:
    """(line number, line) outside fenced code blocks."""
    out, fenced = [], False
    for n, line in enumerate(text.splitlines(), 1):
        if FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            out.append((n, line))
    return out


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: markup dropped, lowercase, punctuation other than - and _
    removed, each space a -."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)      # a link in a heading: its text
    text = text.replace("`", "").lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for _, line in prose_lines(path.read_text()):
        m = HEADING.match(line)
        if not m:
            continue
        base = slug(m.group(2))
        k = seen.get(base, 0)
        seen[base] = k + 1
        out.add(base if k == 0 else f"{base}-{k}")    # GitHub numbers repeated headings
    return out


def links(path: Path) -> list[tuple[int, str]]:
    out = []
    for n, line in prose_lines(path.read_text()):
        for m in LINK.finditer(INLINE_CODE.sub("", line)):
            out.append((n, m.group(1)))
    return out


def broken_links(path: Path, root: Path = ROOT) -> list[str]:
    """Each relative link of `path` whose file, or whose heading, does not exist."""
    bad = []
    for n, target in links(path):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):      # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition("#")
        dest = (path.parent / file_part).resolve() if file_part else path
        where = f"{path.relative_to(root)}:{n}: {target}"
        if not dest.exists():
            bad.append(f"{where}: {file_part} does not exist")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            bad.append(f"{where}: no heading #{anchor} in {dest.relative_to(root)}")
    return bad


def test_slug_rule():
    assert slug("Reference results: the paper's protocol (issue 24)") == "reference-results-the-papers-protocol-issue-24"
    assert slug("Beyond the paper: HIMoS+ (issue 36)") == "beyond-the-paper-himos-issue-36"
    assert slug("Numerics: runs that repeat on every x86-64 machine (issue 34)") == \
        "numerics-runs-that-repeat-on-every-x86-64-machine-issue-34"
    assert slug("Smoke-scale reference: the compact suite (`make reference`)") == \
        "smoke-scale-reference-the-compact-suite-make-reference"


def test_link_check_finds_a_broken_link(tmp_path):
    """The check itself: a missing file, a missing heading and a link in code are told apart."""
    (tmp_path / "other.md").write_text("# Other\n\n## A heading (issue 1)\n")
    page = tmp_path / "page.md"
    page.write_text("# Page\n\n[ok](other.md#a-heading-issue-1) [here](#page) ![img](other.md)\n"
                    "[gone](missing.md) [no anchor](other.md#nothing) `[code](missing.md)`\n"
                    "```\n[in a block](missing.md)\n```\n")
    bad = broken_links(page, root=tmp_path)
    assert len(bad) == 2, bad
    assert "missing.md does not exist" in bad[0] and "no heading #nothing" in bad[1]


def test_there_are_docs_pages():
    assert len(pages()) > 5


@pytest.mark.parametrize("path", pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_links_and_images_resolve(path):
    assert broken_links(path) == []


def test_every_docs_page_is_linked_from_the_readme():
    linked = {(ROOT / t.partition("#")[0]).resolve() for _, t in links(ROOT / "README.md")}
    assert [p.name for p in pages()[1:] if p.resolve() not in linked] == []


def test_readme_is_short():
    n = len((ROOT / "README.md").read_text().splitlines())
    assert n <= README_MAX_LINES, f"README.md has {n} lines, more than {README_MAX_LINES}; move text to docs/"


def test_topic_table_matches_the_topic_table_in_code():
    from himos_core.ros import topics

    text = (ROOT / "docs" / "ros-interfaces.md").read_text()
    rows = re.findall(r"^\| `(/[^`]*)` \| `([^`]*)` \| (\w+) \| (yes|no) \|$", text, re.M)
    assert rows == [(t.name, t.type, t.qos_class, "yes" if t.recorded else "no") for t in topics.TOPICS]
    qos = re.findall(r"^\| (\w+) \| ([a-z ]+) \| (\d+) \| ([a-z ]+) \| ([a-z ]+) \|$", text, re.M)
    assert qos == [(name, q.history.replace("_", " "), str(q.depth), q.durability.replace("_", " "), q.reliability)
                   for name, q in topics.QOS.items()]
    for s in (topics.PLAN_GLOBAL, topics.SURVEY):
        assert f"| `{s.name}` | `{s.type}` " in text
