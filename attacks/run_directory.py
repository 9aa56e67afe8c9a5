"""One run directory per attack job (architecture.md, "Results").

``results.json`` (schema ``advgrasp.run/1``), ``original.obj`` and ``adversarial.obj`` (same
vertex order), ``deformation.npz`` (the lattice stages and their control displacements, so the
same deformation can move other geometry: the simulator's convex pieces, a print's shell),
``grasps.json``, ``history.csv``, ``timings.json`` and, while a run is not finished,
``checkpoint.json`` (with a checksum) and the one before it, ``checkpoint.previous.json``. Every
file is replaced atomically, so an interrupted run leaves a readable directory that the same
command resumes; a damaged checkpoint is resumed from the one before it, or the search restarts,
with a one-line warning that says what was lost.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import zipfile
from pathlib import Path

import numpy as np
import trimesh

from harness.errors import ConfigError
from harness.io import atomic_write_bytes, atomic_write_text, json_safe, replace_file, write_json
from harness.notice import warn

SCHEMA = "advgrasp.run/1"
RESULTS, CHECKPOINT, HISTORY, TIMINGS = "results.json", "checkpoint.json", "history.csv", "timings.json"
PREVIOUS_CHECKPOINT = "checkpoint.previous.json"
ORIGINAL, ADVERSARIAL, GRASPS = "original.obj", "adversarial.obj", "grasps.json"
DEFORMATION = "deformation.npz"
HISTORY_COLUMNS = ("evaluation", "stage", "loss", "best_loss", "temperature", "accepted", "lift_term",
                   "stability_term", "smoothness_term", "max_disp_m", "volume_change", "infeasible")


class RunDirectory:
    """A run directory on disk."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

    def file(self, name: str) -> Path:
        return self.path / name

    def results(self) -> dict | None:
        """The stored results, or None when there are none (a missing or new directory)."""
        path = self.file(RESULTS)
        if not path.is_file():
            return None
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as err:
            raise ConfigError(f"{path}: not readable JSON ({err}); move the directory away to start afresh") from err
        if not isinstance(data, dict) or data.get("schema") != SCHEMA:
            raise ConfigError(f"{path} is not an advgrasp run (schema {data.get('schema')!r})")
        return data

    def prepare(self, fingerprint: str, overwrite: bool) -> str:
        """``new``, ``resume`` or ``complete`` for a run with this configuration fingerprint."""
        if self.path.exists() and not self.path.is_dir():
            raise ConfigError(f"{self.path} exists and is not a directory")
        for stale in self.path.glob(".*.tmp") if self.path.is_dir() else ():
            stale.unlink()  # a write a kill cut short (the run holds the directory: no one else writes)
        existing = self.results()
        if existing is None:
            if self.path.is_dir() and any(self.path.iterdir()) and not overwrite:
                raise ConfigError(f"{self.path} is not empty and holds no advgrasp run; choose another directory")
            return "new"
        if overwrite:
            return "new"
        if existing.get("fingerprint") != fingerprint:
            raise ConfigError(
                f"{self.path} holds a run with another configuration; choose another directory or pass --overwrite"
            )
        return "complete" if existing.get("status") == "complete" else "resume"

    def write_results(self, results: dict) -> None:
        write_json(self.file(RESULTS), results)

    def write_mesh(self, name: str, vertices: np.ndarray, faces: np.ndarray) -> None:
        mesh = trimesh.Trimesh(vertices, faces, process=False, validate=False)
        atomic_write_text(self.file(name), trimesh.exchange.obj.export_obj(mesh, digits=12, include_normals=False,
                                                                            include_color=False, include_texture=False))

    def write_deformation(self, deformation: dict, params: np.ndarray) -> None:
        """``deformation``: the registered name (``name``) and the keyword settings that rebuild it
        (``settings``); ``params`` (M, 3): its parameters."""
        buffer = io.BytesIO()
        np.savez(buffer, name=np.array(deformation["name"]), settings=np.array(json.dumps(json_safe(deformation["settings"]))),
                 params=params)
        atomic_write_bytes(self.file(DEFORMATION), buffer.getvalue())

    def read_deformation(self, vertices: np.ndarray, faces: np.ndarray):
        """The run's deformation of the original mesh (vertices (n, 3), faces (f, 3)) and its
        parameters: ``deformation.displace_points(params, points)`` moves any points with it. A
        file written before deformations were registered holds a lattice's settings."""
        from .registry import make_deformation

        path = self.file(DEFORMATION)
        if not path.is_file():
            raise ConfigError(f"{self.path} has no {DEFORMATION} (an unfinished run, or one from an older version)")
        try:
            with np.load(path) as saved:
                if "name" in saved:
                    name, settings = str(saved["name"]), json.loads(str(saved["settings"]))
                else:
                    name = "lattice"
                    settings = {"stages": [str(s) for s in saved["stages"]], "padding": float(saved["padding"]),
                                "register": bool(saved["register"])}
                params = saved["params"]
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
            raise ConfigError(f"{path} is damaged ({err}); run the attack again into a new directory") from err
        return make_deformation(name, vertices, faces, settings), params

    def write_history(self, rows: list[dict]) -> None:
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=HISTORY_COLUMNS, extrasaction="ignore", lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
        atomic_write_text(self.file(HISTORY), buffer.getvalue())

    def read_history(self) -> list[dict]:
        """The history's rows up to the first that does not read back whole (a cut file)."""
        path = self.file(HISTORY)
        if not path.is_file():
            return []
        rows = []
        try:
            with open(path, newline="") as handle:
                for row in csv.DictReader(handle):
                    if set(row) != set(HISTORY_COLUMNS) or row["evaluation"] != str(len(rows) + 1):
                        break
                    rows.append({key: value if key == "infeasible" else
                                 int(value) if key in ("evaluation", "stage", "accepted") else float(value)
                                 for key, value in row.items()})
        except (OSError, ValueError, TypeError, csv.Error):
            pass  # the rows read so far are whole
        return rows

    def read_resume(self, fingerprint: str) -> tuple[dict, list[dict]] | None:
        """Where an interrupted search stands: its checkpoint (see :meth:`read_checkpoint`) and
        the history rows up to it; None (with a one-line warning where something was lost) when
        it must start afresh."""
        checkpoint = self.read_checkpoint(fingerprint)
        if checkpoint is None:
            return None
        history = self.read_history()
        done = int(checkpoint["state"]["evaluations"])
        if len(history) < done:
            warn(f"{self.file(HISTORY)} holds {len(history)} of the {done} evaluations the checkpoint has: "
                 f"restarting the search from the start ({done} evaluations lost)")
            return None
        return checkpoint, history[:done]

    def write_checkpoint(self, data: dict) -> None:
        """The search's state, with a checksum of its content; the one before it is kept as
        ``checkpoint.previous.json``, to resume from should this one be damaged."""
        path = self.file(CHECKPOINT)
        if path.is_file():
            replace_file(path, self.file(PREVIOUS_CHECKPOINT))
        # compact: json's C encoder writes it (an indented document goes through its pure-Python
        # one, 0.4 s for a 3 MB search state, after each of the physics stage's candidates)
        safe = json_safe(data)
        atomic_write_text(path, json.dumps({**safe, "sha256": _digest(safe)}) + "\n")

    def read_checkpoint(self, fingerprint: str) -> dict | None:
        """The last checkpoint of the run with this fingerprint that reads back whole: the
        latest, or else the one before it, with a one-line warning that says what was lost
        (None: start the search afresh)."""
        problems = []
        for name in (CHECKPOINT, PREVIOUS_CHECKPOINT):
            path = self.file(name)
            if not path.is_file():
                continue
            data, problem = _checked(path, fingerprint)
            if data is not None:
                if problems:
                    warn(f"{'; '.join(problems)}: resuming from {name} at {data['state']['evaluations']} "
                         f"evaluations ({self._lost(data['state']['evaluations'])})")
                return data
            problems.append(f"{path} is damaged ({problem})")
        if problems:
            warn(f"{'; '.join(problems)}: restarting the search from the start ({self._lost(0)})")
        return None

    def _lost(self, resumed_at: int) -> str:
        done = len(self.read_history())
        return f"{max(done - resumed_at, 0)} evaluations lost" if done else "what it held is lost"

    def clear_checkpoint(self) -> None:
        self.file(CHECKPOINT).unlink(missing_ok=True)
        self.file(PREVIOUS_CHECKPOINT).unlink(missing_ok=True)

    def write_timings(self, timings: dict) -> None:
        write_json(self.file(TIMINGS), json_safe(timings))


def _digest(data: dict) -> str:
    """A checksum of a JSON document's content (plain JSON values: a flipped bit in a number still
    parses)."""
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _checked(path: Path, fingerprint: str) -> tuple[dict | None, str]:
    """A checkpoint and '' when it is whole and of this run, else None and what is wrong."""
    try:
        data = json.loads(path.read_bytes())
    except (OSError, ValueError) as err:
        return None, f"not readable JSON: {err}"
    if not isinstance(data, dict) or not isinstance(data.get("state"), dict):
        return None, "not a checkpoint"
    stored = data.pop("sha256", None)
    if stored != _digest(data):
        return None, "its checksum does not match its content"
    if data.get("fingerprint") != fingerprint:
        return None, "it belongs to another configuration"
    return data, ""
