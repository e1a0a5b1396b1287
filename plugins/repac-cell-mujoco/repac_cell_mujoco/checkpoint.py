"""The cell's whole state as bytes, and back (:class:`repac_core.robot.Checkpointing`).

What a resume after a crash needs to find the world where the record says it was:
MuJoCo's integration state (``mj_getState`` with ``mjSTATE_INTEGRATION``: time,
positions, velocities, actuator activations, the solver's warm start, controls,
applied forces, equality states, mocap) and what the physics does not hold, kept
on the Python side of the cell: the arm's and gripper's setpoints, the grip force
(a model field the cell changes), and the rest of a blended motion still to run.
A brick is held by contact and friction alone (no weld), so restoring the
positions restores the grasp.

The bytes are an ``.npz`` archive (read with ``allow_pickle=False``: a checkpoint
is data, never code). It names the model it belongs to, by its sizes and the
SHA-256 of MuJoCo's binary model as built (before any run changed it), so a
checkpoint of another cell (other data, another layout or seed) is refused with
one message naming both, the cell left as it was.
"""

from __future__ import annotations

import hashlib
import io
import json
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
from repac_core.errors import CheckpointError

if TYPE_CHECKING:
    from .cell import MujocoCell

FORMAT = 1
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
    """The cell's state as bytes; changes nothing."""
    m, d = cell.model, cell.mjdata
    state = np.empty(mujoco.mj_stateSize(m, STATE))
    mujoco.mj_getState(m, d, state, STATE)
    meta = {"format": FORMAT, **cell.identity, "active": cell._active is not None}
    arrays: dict[str, Any] = {
        "meta": np.frombuffer(json.dumps(meta).encode(), np.uint8), "state": state,
        "q_ref": np.asarray(cell._q_ref, float), "width_ref": np.array(cell._width_ref),
        "forcerange": np.array(m.actuator_forcerange[cell._act_grip]),
    }
    tail = cell._tail
    if tail is not None:
        arrays.update(tail_target=tail.target, tail_offsets=tail.offsets, tail_velocities=tail.velocities,
                      tail_zone=np.array(tail.zone), tail_next=np.array(tail.next))
    out = io.BytesIO()
    np.savez(out, **arrays)
    return out.getvalue()


def load(cell: MujocoCell, blob: bytes) -> None:
    """Put the state of ``blob`` back into ``cell``; another model's is refused, the cell unchanged."""
    from .motion import Tail

    try:
        with np.load(io.BytesIO(blob), allow_pickle=False) as archive:
            arrays = {k: archive[k] for k in archive.files}
        meta = json.loads(bytes(arrays["meta"]).decode())
    except (OSError, ValueError, KeyError, UnicodeDecodeError) as error:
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
    cell._q_ref = arrays["q_ref"].copy()
    cell._width_ref = float(arrays["width_ref"])
    m.actuator_forcerange[cell._act_grip] = arrays["forcerange"]
    cell._active = None
    cell._tail = None
    if "tail_target" in arrays:
        cell._tail = Tail(arrays["tail_target"], arrays["tail_offsets"], arrays["tail_velocities"],
                          float(arrays["tail_zone"]))
        cell._tail.next = int(arrays["tail_next"])
    mujoco.mj_forward(m, d)
