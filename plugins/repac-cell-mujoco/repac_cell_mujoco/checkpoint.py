"""The cell's whole state as bytes, and back (:class:`repac_core.robot.Checkpointing`).

What a resume after a crash needs to find the world where the record says it was:
MuJoCo's integration state (``mj_getState`` with ``mjSTATE_INTEGRATION``: time,
positions, velocities, actuator activations, the solver's warm start, controls,
applied forces, equality states, mocap) and what the physics does not hold, kept
on the Python side of the cell: the arm's and gripper's setpoints, the grip force
(a model field the cell changes), and the rest of a blended motion still to run.
A brick is held by contact and friction alone (no weld), so restoring the
positions restores the grasp.

The bytes: a marker, a JSON header (format, model, the arrays' names and shapes) and
the arrays as little-endian float64, zlib-compressed (data, never code). Cheap enough
to take at every step: about 100 us, and about 1 kB (resting bricks' zero velocities
compress well), so that the record's transaction stays within a page or two.
It names the model it belongs to, by its sizes and the
SHA-256 of MuJoCo's binary model as built (before any run changed it), so a
checkpoint of another cell (other data, another layout or seed) is refused with
one message naming both, the cell left as it was.
"""

from __future__ import annotations

import hashlib
import json
import zlib
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
from repac_core.errors import CheckpointError

if TYPE_CHECKING:
    from .cell import MujocoCell

FORMAT = 1
_MAGIC = b"repac-mujoco-cell-checkpoint\n"
STATE = mujoco.mjtState.mjSTATE_INTEGRATION
_SIZES = ("nq", "nv", "nu", "na", "nbody", "ngeom", "neq", "nmocap")


def model_identity(model: mujoco.MjModel) -> dict[str, Any]:
    """Sizes and SHA-256 of ``model`` (call it before a run changes model fields)."""
    buffer = np.empty(mujoco.mj_sizeModel(model), np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return {**{k: int(getattr(model, k)) for k in _SIZES}, "sha256": hashlib.sha256(buffer).hexdigest()}


def _describe(identity: dict[str, Any]) -> str:
    sizes = ", ".join(f"{k} {identity.get(k, '?')}" for k in ("nq", "nv", "nu", "nbody"))
    return f"cell of {identity.get('data', '?')} seed {identity.get('seed', '?')} ({sizes}, " \
           f"model sha256 {str(identity.get('sha256', '?'))[:12]})"


def save(cell: MujocoCell) -> bytes:
    """The cell's state as bytes; changes nothing (about 50 us: it is taken at every step)."""
    m, d = cell.model, cell.mjdata
    state = np.empty(mujoco.mj_stateSize(m, STATE))
    mujoco.mj_getState(m, d, state, STATE)
    arrays = [("state", state), ("q_ref", np.asarray(cell._q_ref, float)),
              ("width_ref", np.array([cell._width_ref])),
              ("forcerange", np.asarray(m.actuator_forcerange[cell._act_grip], float))]
    tail = cell._tail
    if tail is not None:
        arrays += [("tail_target", tail.target), ("tail_offsets", tail.offsets),
                   ("tail_velocities", tail.velocities), ("tail_zone", np.array([tail.zone])),
                   ("tail_next", np.array([float(tail.next)]))]
    meta = {"format": FORMAT, **cell.identity,
            "arrays": [(name, list(np.shape(a))) for name, a in arrays]}
    head = json.dumps(meta).encode()
    body = zlib.compress(b"".join(np.ascontiguousarray(a, "<f8").tobytes() for _, a in arrays), 1)
    return _MAGIC + len(head).to_bytes(4, "little") + head + body


def _parse(blob: bytes) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The header and the arrays of a checkpoint; ValueError if it is not one."""
    if not blob.startswith(_MAGIC) or len(blob) < len(_MAGIC) + 4:
        raise ValueError("it does not start as one")
    size = int.from_bytes(blob[len(_MAGIC):len(_MAGIC) + 4], "little")
    start = len(_MAGIC) + 4 + size
    meta = json.loads(blob[len(_MAGIC) + 4:start].decode())
    try:
        blob, start = zlib.decompress(blob[start:]), 0
    except zlib.error as error:
        raise ValueError(f"its data are damaged ({error})") from error
    arrays: dict[str, np.ndarray] = {}
    for name, shape in meta.get("arrays", []) if meta.get("format") == FORMAT else []:
        count = int(np.prod(shape)) if shape else 1
        end = start + 8 * count
        if end > len(blob):
            raise ValueError("it is cut short")
        arrays[name] = np.frombuffer(blob[start:end], "<f8").reshape(shape).copy()
        start = end
    return meta, arrays


def load(cell: MujocoCell, blob: bytes) -> None:
    """Put the state of ``blob`` back into ``cell``; another model's is refused, the cell unchanged."""
    from .motion import Tail

    try:
        meta, arrays = _parse(bytes(blob))
    except (ValueError, UnicodeDecodeError, TypeError) as error:
        raise CheckpointError(f"checkpoint: not a checkpoint of the MuJoCo cell ({error}); "
                              "the cell was left as it was") from error
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint: format {meta.get('format')!r}, this cell reads {FORMAT}; "
                              "the cell was left as it was")
    mine = cell.identity
    if any(meta.get(k) != mine[k] for k in (*_SIZES, "sha256")):
        raise CheckpointError(f"checkpoint of another model: the checkpoint is of the {_describe(meta)}, the "
                              f"configured robot is the {_describe(mine)}; nothing was restored")
    m, d = cell.model, cell.mjdata
    mujoco.mj_setState(m, d, arrays["state"], STATE)
    cell._q_ref = arrays["q_ref"]
    cell._width_ref = float(arrays["width_ref"][0])
    m.actuator_forcerange[cell._act_grip] = arrays["forcerange"]
    cell._active = None
    cell._tail = None
    if "tail_target" in arrays:
        cell._tail = Tail(arrays["tail_target"], arrays["tail_offsets"], arrays["tail_velocities"],
                          float(arrays["tail_zone"][0]))
        cell._tail.next = int(arrays["tail_next"][0])
    mujoco.mj_forward(m, d)
