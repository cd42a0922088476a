"""The README's contents: every link leads to a heading, and every section is listed."""

from __future__ import annotations

import re

from conftest import ROOT

README = ROOT / "README.md"


def github_anchor(heading: str) -> str:
    """The anchor GitHub gives a heading: lower case, punctuation dropped (not ``-`` or ``_``),
    each space a hyphen (``Performance (`python -m x`)`` -> ``performance-python--m-x``)."""
    kept = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return kept.replace(" ", "-")


def test_github_anchor_is_githubs_rule():
    assert (
        github_anchor("Performance (`python -m hrc_viz.bench`)")
        == "performance-python--m-hrc_vizbench"
    )
    assert github_anchor("Your own recordings, step by step") == "your-own-recordings-step-by-step"
    assert (
        github_anchor("Collaboration benchmark: does knowing the worker's intention pay off?")
        == "collaboration-benchmark-does-knowing-the-workers-intention-pay-off"
    )


def test_the_contents_lead_to_the_readmes_headings_and_list_every_section():
    text = README.read_text()
    in_code = False
    headings = []
    for line in text.splitlines():
        if line.startswith("```"):
            in_code = not in_code
        elif not in_code and (m := re.match(r"#{2,3} (.+)", line)):
            headings.append(m.group(1))
    anchors = {github_anchor(h) for h in headings}
    contents = text.split("## Contents\n", 1)[1].split("\n## ", 1)[0]
    links = re.findall(r"\]\(#([^)]+)\)", contents)
    assert links, "the README has no contents list"
    assert [a for a in links if a not in anchors] == [], "contents links to no heading"
    listed = set(links)
    missing = [h for h in headings if h != "Contents" and github_anchor(h) not in listed]
    assert missing == [], "sections missing from the contents"
