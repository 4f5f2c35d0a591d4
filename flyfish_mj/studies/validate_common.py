"""Shared pieces of `flyfish-mj validate`'s cases (studies/validate.py, validate_bem.py): a check
and a case's verdict, the report's number formats and tables, matplotlib (Agg)."""

from __future__ import annotations

from typing import Any

import numpy as np


def _check(name: str, errors, tolerance: float, note: str = "", graded: bool = True,
           headline: bool | None = None) -> dict[str, Any]:
    """Returns a check: its largest |error|, tolerance, pass. graded: counts for the case's verdict;
    headline: one of the case's stated bounds (default: graded), eligible as the case's headline error."""
    e = float(np.max(np.abs(np.asarray(errors, float)))) if len(errors) else 0.0
    return {"check": name, "max_rel_error": e, "tolerance": tolerance, "pass": bool(e <= tolerance),
            "note": note, "graded": graded, "headline": graded if headline is None else headline}


def _finish(case: dict[str, Any]) -> dict[str, Any]:
    """Sets the case's verdict and headline: pass = every graded check passes; the headline error and
    tolerance are those of the binding check, the failing graded check with the largest error /
    tolerance, or where all pass the headline check (the cases' stated bounds) with the largest ratio."""
    graded = [c for c in case["checks"] if c["graded"]]
    failed = [c for c in graded if not c["pass"]]
    pool = failed or [c for c in graded if c["headline"]] or graded
    bind = max(pool, key=lambda c: c["max_rel_error"] / c["tolerance"])
    case["max_rel_error"] = bind["max_rel_error"]
    case["tolerance"] = bind["tolerance"]
    case["binding_check"] = bind["check"]
    case["pass"] = not failed
    case["failed_checks"] = [c["check"] for c in failed]
    return case


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _fmt(x, nd: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    ax = abs(x)
    if ax != 0 and (ax >= 1e5 or ax < 1e-3):
        return f"{x:.3e}"
    if ax >= 1:
        return f"{x:.{nd}g}"
    return f"{x:.{nd}f}".rstrip("0").rstrip(".") if ax else "0"


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:+.2f} %"


def _abs_pct(x) -> str:
    x = 100 * abs(x)
    return f"{x:.2f} %" if x >= 0.01 or x == 0.0 else f"{x:.1e} %"


def _tol(x) -> str:
    return f"{100 * x:.3g} %" if x >= 1e-3 else f"{100 * x:.0e} %"


def _table(headers, rows) -> str:
    out = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    return "\n".join(out + ["| " + " | ".join(r) + " |" for r in rows])
