#!/usr/bin/env python3
"""Check the relative links of the project's Markdown files: every target file exists, and a
`#anchor` into a Markdown file names one of its headings (GitHub's slugs). Links to the web
are not fetched. Prints each broken link with its file and line; exits 1 when there is one.

    scripts/check-links.py [FILE.md ...]     (default: every tracked .md outside fuzz/)
"""
import os
import re
import subprocess
import sys

LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
HEADING = re.compile(r"(#{1,6}) (.*)")


def slug(heading):
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    s = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return s.replace(" ", "-")


def outside_code(lines):
    """The lines of a Markdown file outside fenced code blocks, with their numbers, and with
    inline code spans blanked (a link shown as code is not a link)."""
    fence = False
    for n, line in enumerate(lines, 1):
        if line.lstrip().startswith("```"):
            fence = not fence
            continue
        if not fence:
            yield n, re.sub(r"`[^`]*`", "``", line)


def heading_texts(path):
    """The heading texts of a Markdown file outside code blocks, inline code kept (GitHub's
    slugs keep the code's words)."""
    with open(path, encoding="utf-8") as f:
        text = f.read().split("\n")
    fence, out = False, []
    for line in text:
        if line.lstrip().startswith("```"):
            fence = not fence
        elif not fence and HEADING.match(line):
            out.append(HEADING.match(line).group(2))
    return out


def file_anchors(path):
    """Every anchor a Markdown file offers: its headings' slugs, repeats numbered as GitHub does."""
    seen, out = {}, set()
    for h in heading_texts(path):
        s = slug(h)
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.add(s if n == 0 else "%s-%d" % (s, n))
    return out


def broken_links(path):
    """(line, target, why) of each broken relative link in one Markdown file."""
    with open(path, encoding="utf-8") as f:
        lines = f.read().split("\n")
    here = os.path.dirname(path)
    for n, line in outside_code(lines):
        for target in LINK.findall(line):
            if re.match(r"[a-z][a-z0-9+.-]*:", target):
                continue  # http:, https:, mailto:, file:
            name, _, anchor = target.partition("#")
            dest = os.path.normpath(os.path.join(here, name)) if name else path
            if not os.path.exists(dest):
                yield n, target, "no such file"
            elif anchor and dest.endswith(".md") and anchor not in file_anchors(dest):
                yield n, target, "no heading #" + anchor


def tracked_markdown():
    out = subprocess.run(["git", "ls-files", "*.md"], capture_output=True, text=True, check=True)
    return [p for p in out.stdout.split() if not p.startswith("fuzz/")]


def main(argv):
    top = subprocess.run(["git", "rev-parse", "--show-toplevel"], capture_output=True,
                         text=True, check=True).stdout.strip()
    os.chdir(top)
    files = argv or tracked_markdown()
    bad = 0
    for path in files:
        for n, target, why in broken_links(path):
            print("%s:%d: %s: %s" % (path, n, target, why))
            bad += 1
    print("%d files, %d broken links" % (len(files), bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
