#!/usr/bin/env python3
"""Rewrites the README's *Results in brief* from a `flyfish-mj reproduce` run's results.json, and
records the numbers it quotes in docs/report_numbers.json (flyfish_mj/studies/brief.py).

    flyfish-mj reproduce --out results && python scripts/update_readme_numbers.py results/results.json
"""

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from flyfish_mj.outputs import write_text_atomic  # noqa: E402
from flyfish_mj.studies import brief  # noqa: E402

RECORD = ROOT / "docs" / "report_numbers.json"
README = ROOT / "README.md"


def update(results: dict, readme: Path = README, record: Path = RECORD) -> str:
    """Writes the README's paragraph and the record from results; returns the paragraph."""
    failed = results["meta"].get("failed_runs")
    if failed:
        raise SystemExit(f"update_readme_numbers: the run has failed runs ({', '.join(failed)}): not recording it")
    rec = brief.record(results)
    text = brief.brief(rec)
    if text != brief.brief(results):
        raise SystemExit("update_readme_numbers: the record does not hold every number the paragraph reads")
    write_text_atomic(readme, brief.replace_block(readme.read_text(), text))
    write_text_atomic(record, json.dumps(rec, indent=1, sort_keys=True) + "\n")
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path, help="results.json of a `flyfish-mj reproduce` run")
    args = ap.parse_args(argv)
    try:
        results = json.loads(args.results.read_text())
    except (OSError, ValueError) as exc:
        print(f"update_readme_numbers: cannot read {args.results}: {exc}", file=sys.stderr)
        return 2
    print(update(results))
    print(f"wrote {README.name} (Results in brief) and {RECORD.relative_to(ROOT)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
