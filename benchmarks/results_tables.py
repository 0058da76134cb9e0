"""Put the tables that ``diffusebot table`` wrote into a Markdown document, so the document's
figures are the cells' and cannot drift from them.

A block of the document such as

    <!-- table: results/standard/table1.md -->
    (anything)
    <!-- /table -->

gets the named file's text (a path relative to the repository root) between its two markers.

    python benchmarks/results_tables.py docs/RESULTS.md            # rewrite the blocks
    python benchmarks/results_tables.py docs/RESULTS.md --check    # exit 1 where a block is stale

After ``diffusebot --seed 0 table --profile standard -o results/standard`` (which rewrites
``results/standard/table*.md`` from the committed cells), run the first command and commit both.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from diffusebot_cli.artifacts import atomic_path

REPO = Path(__file__).resolve().parent.parent
_OPEN = re.compile(r"^<!-- table: (?P<path>\S+) -->\n", re.M)
_CLOSE = "<!-- /table -->\n"


def splice(text: str, root: Path = REPO) -> str:
    """``text`` with every table block's body replaced by its file's contents.

    Raises
    ------
    ValueError
        A block has no closing marker, or names a file that does not exist.
    """
    out, pos = [], 0
    for match in _OPEN.finditer(text):
        if match.start() < pos:
            raise ValueError(f"a table block opens inside the block before it: {match.group('path')}")
        end = text.find(_CLOSE, match.end())
        if end < 0:
            raise ValueError(f"the table block of {match.group('path')} has no closing '{_CLOSE.strip()}'")
        source = root / match.group("path")
        if not source.is_file():
            raise ValueError(f"the table block names {match.group('path')}, which does not exist")
        body = source.read_text()
        out += [text[pos:match.end()], body if body.endswith("\n") else body + "\n"]
        pos = end
    return "".join(out) + text[pos:]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("document", type=Path)
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 where a block is stale")
    args = parser.parse_args(argv)
    try:
        text = args.document.read_text()
        new = splice(text)
    except (OSError, ValueError) as err:
        print(f"error: {args.document}: {err}", file=sys.stderr)
        return 2
    if args.check:
        if new != text:
            print(f"{args.document}: a table block differs from its file; run without --check", file=sys.stderr)
            return 1
        return 0
    if new != text:
        with atomic_path(args.document) as tmp:
            tmp.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
