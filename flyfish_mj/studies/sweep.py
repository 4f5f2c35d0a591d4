"""`flyfish-mj sweep`: many headless runs over a grid, resumable, on local processes or Dask.

Layout of the output folder DIR:
  sweep.json           the grid, the base parameters and the run hashes (a resume must match it)
  runs/<hash>.json     one file per run, written atomically once it finished; <hash> is the
                       first 16 hex digits of sha256(params.to_toml) of the run's full configuration
  runs/<hash>.mcap     the run's MCAP log (--mcap), written before its .json
  results.csv/.parquet one row per grid point in grid order, rebuilt from runs/ at the end
The client process writes every file; workers only return results, so remote Dask workers need
no shared file system. Each worker process runs one simulation at a time (MuJoCo's callbacks
are process-global).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..params import Params, to_toml
from .batch import Task, _dask_client, _versions, run_batch
from .grid import Grid, expand, grid_dict, point_params, run_hash

SWEEP_FORMAT = 1


@dataclass
class Plan:
    """A validated sweep: output folder, grid, base parameters, points and their run hashes."""

    out: Path
    grid: Grid
    base: Params
    points: list[dict[str, Any]]
    hashes: list[str]
    first: dict[str, int]  # distinct run hash -> its first point, in grid order

    def config(self, h: str) -> str:
        """Returns the full parameter TOML of run h (rebuilt on demand: a big sweep keeps only hashes)."""
        return to_toml(point_params(self.base, self.points[self.first[h]]))

    def spec(self) -> dict[str, Any]:
        """Returns the content of sweep.json."""
        import hashlib

        return json.loads(json.dumps({
            "flyfish_mj_sweep": SWEEP_FORMAT,
            "grid": grid_dict(self.grid),
            "n_runs": len(self.points),
            "runs_sha256": hashlib.sha256(",".join(self.hashes).encode()).hexdigest(),
            "base": self.base.flat(),
        }))


def plan_sweep(base: Params, grid: Grid, out: Path | str) -> Plan:
    """Returns the Plan, with every point validated (ConfigError before anything runs)."""
    points = expand(grid)
    hashes = [run_hash(point_params(base, p)) for p in points]
    first: dict[str, int] = {}
    for i, h in enumerate(hashes):
        first.setdefault(h, i)
    return Plan(Path(out), grid, base, points, hashes, first)


# --------------------------------------------------------------------------- worker side

def _lock(out: Path):
    """Returns an open lock file held exclusively (ConfigError if another sweep holds it)."""
    import fcntl

    fh = open(out / ".sweep.lock", "w")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        raise ConfigError(f"another sweep is writing to {out} (its lock is held); wait for it or use another --out")
    return fh


def _spec_diff(old: dict[str, Any], new: dict[str, Any]) -> str:
    diffs = []
    for k in sorted(set(old) | set(new)):
        if k == "base" and isinstance(old.get(k), dict):
            for key in sorted(set(old[k]) | set(new[k])):
                if old[k].get(key) != new[k].get(key):
                    diffs.append(f"{key}: {old[k].get(key)!r} there, {new[k].get(key)!r} now")
        elif old.get(k) != new.get(k) and k != "runs_sha256":
            diffs.append(f"{k}: {json.dumps(old.get(k))} there, {json.dumps(new.get(k))} now")
    return "; ".join(diffs[:6]) or "the run configurations differ"


def _prepare_out(plan: Plan, force: bool) -> None:
    """Checks (or writes) DIR/sweep.json; raises ConfigError on a resume into a different sweep."""
    from ..outputs import write_text_atomic

    out, spec = plan.out, plan.spec()
    path = out / "sweep.json"
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            old = None
        if old != spec and not force:
            why = _spec_diff(old, spec) if isinstance(old, dict) else "it cannot be read"
            raise ConfigError(
                f"{path} describes a different sweep ({why}); use another --out, or --force to replace "
                f"sweep.json (run files whose full configuration matches are reused)"
            )
        if old == spec:
            return
    write_text_atomic(path, json.dumps(spec, indent=1) + "\n")


def _check_out(out: Path, force: bool) -> None:
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out} is a file; give a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / "sweep.json").exists() and not force:
        raise ConfigError(f"--out {out} is not empty and holds no sweep.json; give a new or sweep folder")
    if not out.exists() and not out.parent.is_dir():
        raise ConfigError(f"the folder above --out ({out.parent}) does not exist")


def load_run(plan: Plan, h: str) -> dict[str, Any] | None:
    """Returns run h's finished record from DIR/runs, or None if missing, unreadable or for another config."""
    try:
        rec = json.loads((plan.out / "runs" / f"{h}.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or rec.get("hash") != h or "status" not in rec or rec.get("params") != plan.config(h):
        return None
    return rec


def _slim(rec: dict[str, Any]) -> dict[str, Any]:
    """Returns what the results tables need of a run record (a big sweep keeps only this in memory)."""
    return {k: rec.get(k) for k in ("status", "message", "metrics", "wall_time_s")}


def run_sweep(plan: Plan, workers: int = 1, backend: str = "local", address: str | None = None,
              mcap_rate: float | None = None, force: bool = False, progress: bool = True) -> dict[str, Any]:
    """Runs what is missing of the plan, then rebuilds the results tables; returns counts and timings."""
    from ..outputs import write_bytes_atomic, write_text_atomic
    from .sweep_plot import write_results

    out = plan.out
    _check_out(out, force)
    # an unreachable scheduler is bad input: find out before anything is written
    client = _dask_client(address, workers)[0] if backend == "dask" and address else None
    runs, lock = out / "runs", None
    try:
        out.mkdir(exist_ok=True)
        lock = _lock(out)
        _prepare_out(plan, force)
        runs.mkdir(exist_ok=True)
        for stale in [p for d in (runs, out) for pat in (".*.part", ".*.probe") for p in d.glob(pat)]:
            stale.unlink(missing_ok=True)  # temp files of a killed sweep: writes, writability probes (we hold the lock)
        records: dict[str, dict[str, Any]] = {}
        for h in plan.first:
            rec = load_run(plan, h)
            if rec is not None and (mcap_rate is None or (runs / f"{h}.mcap").exists()):
                records[h] = _slim(rec)
        todo = [h for h in plan.first if h not in records]
        resumed = len(records)
        here = _versions()
        from tqdm import tqdm

        bar = tqdm(total=len(plan.first), initial=resumed, unit="run", desc="sweep", file=sys.stderr,
                   disable=not progress, dynamic_ncols=True, smoothing=0.1)

        def on_result(rec: dict[str, Any]) -> None:
            h = rec.pop("key")
            rec = {"hash": h, **rec}
            if rec.get("versions") not in (None, here):
                rec.update(status="error", metrics={}, message=f"worker runs {rec['versions']}, client {here}")
            mcap = rec.pop("mcap", None)
            if mcap is not None:
                write_bytes_atomic(runs / f"{h}.mcap", mcap)
            rec["point"] = plan.points[plan.first[h]]
            rec["params"] = plan.config(h)
            write_text_atomic(runs / f"{h}.json", json.dumps(rec, indent=1, allow_nan=False) + "\n")
            records[h] = _slim(rec)
            if rec["status"] != "ok" and progress:
                bar.write(f"run {h} {rec['point']}: {rec['status']}: {rec['message']}", file=sys.stderr)
            bar.update(1)

        try:
            run_s = 0.0
            if todo:
                run_s = run_batch(todo, lambda h: Task(h, plan.config(h), mcap_rate), on_result, workers=workers,
                                  backend=backend, address=address, client=client)
                client = None  # a Dask client is closed by run_batch
        except KeyboardInterrupt:
            bar.close()
            print(f"sweep interrupted: {len(records)} of {len(plan.first)} runs kept in {runs}; "
                  "run the same command to finish it", file=sys.stderr)
            raise
        finally:
            bar.close()
        tables = write_results(plan, records)
    finally:
        if lock is not None:
            lock.close()
        if client is not None:
            client.close()
    counts = {s: sum(1 for h in plan.first if records[h]["status"] == s) for s in ("ok", "diverged", "error")}
    return {"runs": len(plan.points), "unique_runs": len(plan.first), "resumed": resumed,
            "executed": len(todo), **counts, "run_s": run_s, **tables}


# --------------------------------------------------------------------------- CLI and bench
