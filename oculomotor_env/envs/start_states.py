"""Settled fixation states: what the paper's fixation controller reaches at a gaze.

Saccade-v0 starts every episode in one of these (not with zero activations). Computing one
costs about a second (0.3 s of QP fixation), so they are cached: in memory per process, on disk
under ``$XDG_CACHE_HOME/oculomotor_env`` (or ``~/.cache``), and shipped for the default plant in
``oculomotor_env/data/``. A cache entry is keyed by a hash of the compiled model and the MuJoCo
version, so a changed parameter never reuses a stale state.
"""

from __future__ import annotations

import hashlib
import os
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np

from oculomotor_env.plant import Plant

SETTLE_S = 0.3
_MEMORY: dict[tuple[str, float, float], np.ndarray] = {}


def model_key(plant: Plant) -> str:
    h = hashlib.sha256(plant.plant_model.to_xml().encode())
    h.update(mujoco.__version__.encode())
    return h.hexdigest()[:16]


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "oculomotor_env"


def _files(key: str) -> list[Path]:
    shipped = Path(str(resources.files("oculomotor_env").joinpath("data")))
    return [shipped / f"fixation_states_{key}.npz", _cache_dir() / f"fixation_states_{key}.npz"]


def _load_disk(key: str) -> None:
    for f in _files(key):
        if f.exists():
            with np.load(f) as z:
                for g, s in zip(z["gazes"], z["states"]):
                    _MEMORY.setdefault((key, float(g[0]), float(g[1])), s)


def compute_settled_state(plant: Plant, gaze_deg) -> np.ndarray:
    """Run the paper's QP fixation controller for SETTLE_S at ``gaze_deg`` and return the state."""
    from agents.qp import QPController

    ctrl = QPController(plant)
    plant.reset(gaze_deg=gaze_deg)
    ctrl.fixate(gaze_deg)
    for _ in range(int(round(SETTLE_S / ctrl.control_interval))):
        ctrl.step()
    state = plant.get_state()
    state[0] = 0.0  # time
    return state


def settled_states(plant: Plant, gazes, save: bool = True) -> dict[tuple[float, float], np.ndarray]:
    """States for every gaze (h, v) in deg, from the caches or computed (then cached)."""
    key = model_key(plant)
    if not any(k[0] == key for k in _MEMORY):
        _load_disk(key)
    out, missing = {}, []
    for g in gazes:
        g = (float(g[0]), float(g[1]))
        s = _MEMORY.get((key, *g))
        if s is None:
            missing.append(g)
        else:
            out[g] = s
    if missing:
        snapshot = plant.get_state()
        for g in missing:
            out[g] = _MEMORY[(key, *g)] = compute_settled_state(plant, g)
        plant.set_state(snapshot)
        if save:
            _save(key, _cache_dir() / f"fixation_states_{key}.npz")
    return out


def _save(key: str, path: Path) -> None:
    entries = {k[1:]: v for k, v in _MEMORY.items() if k[0] == key}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + f".{os.getpid()}.tmp.npz")
        np.savez(tmp, gazes=np.array(list(entries)), states=np.array(list(entries.values())))
        tmp.replace(path)  # atomic: a concurrent reader sees the old or the new file
    except OSError:
        pass  # a read-only home only costs recomputation


def ship_default_states(gazes, out_dir: Path | None = None, prune: bool = False) -> Path:
    """Compute and write the settled states of the default plant to ``out_dir``.

    ``out_dir`` defaults to the user cache (never the package's own data at run time: developers
    pass ``oculomotor_env/data`` explicitly). ``prune`` removes the folder's other
    ``fixation_states_*.npz`` files, only after this one was written.
    """
    gazes = list(gazes)
    if not gazes:
        raise ValueError("no gaze to compute: the grid is empty")
    plant = Plant()
    settled_states(plant, gazes, save=False)
    key = model_key(plant)
    out_dir = Path(out_dir) if out_dir is not None else _cache_dir()
    path = out_dir / f"fixation_states_{key}.npz"
    out_dir.mkdir(parents=True, exist_ok=True)
    entries = {k[1:]: v for k, v in _MEMORY.items() if k[0] == key}
    tmp = path.with_name(path.name + f".{os.getpid()}.tmp.npz")
    np.savez(tmp, gazes=np.array(list(entries)), states=np.array(list(entries.values())))
    tmp.replace(path)  # errors propagate: the caller asked for this file
    if prune:
        for old in out_dir.glob("fixation_states_*.npz"):
            if old != path:
                old.unlink()
    return path
