"""Build the cell's MJCF model with dm_control.mjcf from the YAML data.

Collision groups: static parts (table, trays, storage, baseplate) have contype 9
and conaffinity 0; bricks 1/1; palm and finger links 0/1; pads 0/8; arm links
0/0 (visual only, the cell layout keeps them clear of the table). So bricks touch
everything, the gripper touches bricks and static parts but not itself, and no
static pair is ever tested. Pad-brick contacts come from explicit ``pair``
elements instead, because only a pair can set the friction rows' own damping
(``solreffriction``), see :func:`_pad_pairs`.
"""

from __future__ import annotations

import math

from dm_control import mjcf

from .data import CellData
from .layout import BrickInstance, baseplate_location, storage_locations
from .poses import yaw_quat

ARM_PREFIX = "arm_"
TCP_SITE = "tcp"
FINGER_JOINTS = ("finger_left", "finger_right")
PAD_GEOMS = ("pad_left", "pad_right")
GRIPPER_ACTUATOR = "gripper"

_STATIC = {"contype": 1 | 8, "conaffinity": 0}
_BRICK = {"contype": 1, "conaffinity": 1}
_GRIPPER = {"contype": 0, "conaffinity": 1}
_VISUAL = {"contype": 0, "conaffinity": 0, "group": 1}
# Pads touch static parts through bit 8 and bricks only through explicit pairs.
_PAD = {"contype": 0, "conaffinity": 8}

_ARM_GREY = [0.9, 0.5, 0.1, 1.0]  # ABB orange
_GRIPPER_GREY = [0.2, 0.2, 0.22, 1.0]


def build_model(data: CellData, bricks: list[BrickInstance]) -> mjcf.RootElement:
    """The whole cell as an MJCF root element, ready for ``mjcf.Physics``."""
    root = mjcf.RootElement(model="lego_cell")
    _options(root, data)
    _static_parts(root, data)
    flange = _arm(root, data)
    _gripper(root, flange, data)
    for brick in bricks:
        _brick(root, data, brick)
        _pad_pairs(root, data, brick)
    _camera(root, data)
    return root


def _options(root: mjcf.RootElement, data: CellData) -> None:
    physics = data.cell["physics"]
    root.compiler.angle = "radian"
    root.compiler.autolimits = True
    root.option.timestep = physics["timestep"]
    root.option.integrator = physics["integrator"]
    root.option.cone = physics.get("cone", "pyramidal")
    if physics.get("sleep", True):
        root.option.flag.sleep = "enable"
    # Fast software rendering (CELL_FACTS: ~9 ms instead of ~113 ms a frame).
    root.visual.quality.offsamples = 0
    root.visual.quality.shadowsize = 0
    width, height = data.cell["camera"]["resolution"]
    getattr(root.visual, "global").offwidth = max(640, width)
    getattr(root.visual, "global").offheight = max(480, height)
    root.visual.headlight.ambient = [0.3, 0.3, 0.3]
    root.visual.headlight.diffuse = [0.3, 0.3, 0.3]
    root.visual.headlight.specular = [0.0, 0.0, 0.0]
    root.worldbody.add("light", name="top", pos=[0.4, 0, 3.0], dir=[0, 0, -1], directional=True,
                       castshadow=False, diffuse=[0.4, 0.4, 0.4], specular=[0.0, 0.0, 0.0])


def _static_parts(root: mjcf.RootElement, data: CellData) -> None:
    wb = root.worldbody
    table = data.cell["table"]
    top = data.table_top
    sx, sy = (s / 2 for s in table["size"])
    cx, cy = table["centre"]
    wb.add("geom", name="floor", type="plane", size=[3, 3, 0.1], rgba=[0.8, 0.8, 0.8, 1], **_VISUAL)
    wb.add("geom", name="table", type="box", size=[sx, sy, 0.02], pos=[cx, cy, top - 0.02],
           rgba=[0.75, 0.7, 0.6, 1], **_STATIC)
    for i, (dx, dy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        wb.add("geom", name=f"table_leg{i}", type="box", size=[0.03, 0.03, (top - 0.04) / 2],
               pos=[cx + dx * (sx - 0.05), cy + dy * (sy - 0.05), (top - 0.04) / 2],
               rgba=[0.4, 0.4, 0.4, 1], **_VISUAL)
    _baseplate(wb, data)
    for tray in data.layout["trays"]:
        _tray(wb, data, tray)
    _storage(wb, data)


def _baseplate(wb: mjcf.Element, data: CellData) -> None:
    if "baseplate" not in data.layout:  # a layout for another job may leave it out
        return
    plate = data.layout["baseplate"]
    loc = baseplate_location(data)
    half = [n * data.bricks["pitch"] / 2 for n in plate["studs"]]
    t = plate["thickness"] / 2
    wb.add("geom", name=plate["name"], type="box", size=[*half, t],
           pos=[loc.pose[0], loc.pose[1], loc.pose[2] - t], quat=loc.pose[3:],
           rgba=plate["rgba"], **_STATIC)


def _tray(wb: mjcf.Element, data: CellData, tray: dict) -> None:
    g = data.layout["tray_geometry"]
    hx = (tray["grid"][0] - 1) * tray["pitch"][0] / 2 + g["margin"]
    hy = (tray["grid"][1] - 1) * tray["pitch"][1] / 2 + g["margin"]
    body = wb.add("body", name=tray["name"], pos=[*tray["pos"], data.table_top],
                  quat=yaw_quat(math.radians(tray["yaw_deg"])))
    f = g["floor_thickness"] / 2
    body.add("geom", name=f"{tray['name']}_floor", type="box", size=[hx, hy, f], pos=[0, 0, f],
             rgba=g["rgba"], **_STATIC)
    rt, rh = g["rim_thickness"] / 2, g["rim_height"] / 2
    z = 2 * f + rh
    for i, (pos, size) in enumerate([
        ([hx - rt, 0, z], [rt, hy, rh]), ([-hx + rt, 0, z], [rt, hy, rh]),
        ([0, hy - rt, z], [hx, rt, rh]), ([0, -hy + rt, z], [hx, rt, rh]),
    ]):
        body.add("geom", name=f"{tray['name']}_rim{i}", type="box", size=size, pos=pos,
                 rgba=g["rgba"], **_STATIC)


def _storage(wb: mjcf.Element, data: CellData) -> None:
    storage = data.layout["storage"]
    rows = storage["rows"]
    hx = len(rows[0]) * storage["pitch"][0] / 2 + 0.01
    hy = len(rows) * storage["pitch"][1] / 2 + 0.01
    t = storage["thickness"] / 2
    wb.add("geom", name=storage["name"], type="box", size=[hx, hy, t],
           pos=[*storage["pos"], data.table_top + t], quat=yaw_quat(math.radians(storage["yaw_deg"])),
           rgba=storage["rgba"], **_STATIC)
    types = data.brick_types
    for loc in storage_locations(data):
        half = types[loc.brick_type].half_size
        wb.add("geom", name=f"{loc.name}_marker", type="box", size=[half[0], half[1], 0.0002],
               pos=[loc.pose[0], loc.pose[1], loc.pose[2] + 0.0001], quat=loc.pose[3:],
               rgba=[0.9, 0.9, 0.9, 0.6] if half[0] > half[1] else [0.6, 0.6, 0.6, 0.6], **_VISUAL)


def _arm(root: mjcf.RootElement, data: CellData) -> mjcf.Element:
    """The IRB 140 chain; returns the body of the flange (link 6)."""
    arm = data.cell["arm"]
    joints = data.joints
    masses = arm["link_masses"]
    p = ARM_PREFIX
    base = root.worldbody.add("body", name=f"{p}base", pos=[*arm["base"], data.table_top])
    base.add("geom", type="cylinder", size=[0.11, 0.06], pos=[0, 0, 0.06], rgba=_ARM_GREY, **_VISUAL)
    # Each link: (parent offset, joint axis, visual capsule fromto or sphere).
    h, a1, a2, d4, d6 = (arm[k] for k in ("base_height", "a1", "a2", "d4", "d6"))
    chain = [
        ([0, 0, 0], [0, 0, 1], [0, 0, 0.12, 0, 0, h - 0.05], 0.08),
        ([a1, 0, h], [0, 1, 0], [0, 0, 0, 0, 0, a2], 0.06),
        ([0, 0, a2], [0, 1, 0], [-0.05, 0, 0, 0.2, 0, 0], 0.055),
        ([0.2, 0, 0], [1, 0, 0], [0, 0, 0, d4 - 0.25, 0, 0], 0.045),
        ([d4 - 0.2, 0, 0], [0, 1, 0], [0, -0.04, 0, 0, 0.04, 0], 0.04),
        ([0, 0, 0], [1, 0, 0], [0.02, 0, 0, d6, 0, 0], 0.032),
    ]
    parent = base
    for i, ((offset, axis, fromto, radius), spec, mass) in enumerate(zip(chain, joints, masses, strict=True)):
        body = parent.add("body", name=f"{p}link{i + 1}", pos=offset, gravcomp=1)
        body.add("joint", name=spec.name, type="hinge", axis=axis, range=[spec.lower, spec.upper],
                 armature=spec.armature, damping=0.0)
        body.add("geom", type="capsule", fromto=fromto, size=[radius], mass=mass,
                 rgba=_ARM_GREY, **_VISUAL)
        parent = body
    if len(joints) != 6:
        raise ValueError("the arm needs exactly 6 joints")
    for spec in joints:
        # Position term kp (q_ref - q) plus velocity term kv (qdot_ref - qdot): a PD
        # with velocity feed-forward, so the arm does not lag behind the profile.
        root.actuator.add("general", name=f"{spec.name}_pos", joint=spec.name,
                          gainprm=[spec.kp], biastype="affine", biasprm=[0, -spec.kp, 0])
        root.actuator.add("general", name=f"{spec.name}_vel", joint=spec.name,
                          gainprm=[spec.kv], biastype="affine", biasprm=[0, 0, -spec.kv])
    return parent


def _gripper(root: mjcf.RootElement, flange: mjcf.Element, data: CellData) -> None:
    """A 2F-85-like gripper on the flange; its z axis points out of the flange."""
    g = data.cell["gripper"]
    d6 = data.cell["arm"]["d6"]
    # ABB tool0: z out of the flange (+x of link 6), x towards -z at the zero pose.
    body = flange.add("body", name="gripper", pos=[d6, 0, 0], quat=[math.sqrt(0.5), 0, math.sqrt(0.5), 0],
                      gravcomp=1)
    palm = g["palm_length"]
    body.add("geom", name="coupling", type="cylinder", size=[0.038, 0.01], pos=[0, 0, 0.01],
             mass=0.1, rgba=_GRIPPER_GREY, **_GRIPPER)
    body.add("geom", name="palm", type="box", size=[0.045, 0.022, (palm - 0.02) / 2],
             pos=[0, 0, 0.02 + (palm - 0.02) / 2], mass=g["mass"] - 0.1 - 2 * g["finger_mass"],
             rgba=_GRIPPER_GREY, **_GRIPPER)
    tcp = g["tcp_offset"]
    body.add("site", name=TCP_SITE, pos=[0, 0, tcp], size=[0.002], rgba=[1, 0, 0, 1], group=2)
    pad = g["pad"]
    t, w, hh = pad["half_thickness"], pad["half_width"], pad["half_height"]
    # The finger links end at the pads' upper edge: below it only the pads stick out,
    # so open fingers fit between a brick and its neighbours or a tray rim.
    link_h = (tcp - hh + 0.002 - palm) / 2
    for side, sign in (("left", 1), ("right", -1)):
        finger = body.add("body", name=f"finger_{side}", gravcomp=1)
        finger.add("joint", name=f"finger_{side}", type="slide", axis=[sign, 0, 0],
                   range=[0, g["stroke"] / 2], damping=g["finger_damping"], armature=0.01)
        finger.add("geom", name=f"finger_{side}_link", type="box", size=[0.004, w + 0.002, link_h],
                   pos=[sign * (2 * t + 0.004), 0, palm + link_h], mass=g["finger_mass"] * 0.8,
                   rgba=_GRIPPER_GREY, **_GRIPPER)
        finger.add("geom", name=f"pad_{side}", type="box", size=[t, w, hh], pos=[sign * t, 0, tcp],
                   mass=g["finger_mass"] * 0.2, rgba=[0.1, 0.1, 0.1, 1], friction=g["pad_friction"],
                   solref=g["pad_solref"], solimp=g["pad_solimp"], condim=4, priority=1, **_PAD)
    # Jaws self-centre: the right finger follows the left one.
    root.equality.add("joint", name="finger_coupling", joint1="finger_left", joint2="finger_right",
                      polycoef=[0, 1, 0, 0, 0], solref=[0.005, 1])
    width = root.tendon.add("fixed", name="width")
    width.add("joint", joint="finger_left", coef=1)
    width.add("joint", joint="finger_right", coef=1)
    fmax = g["force_range"][1]
    root.actuator.add("general", name=GRIPPER_ACTUATOR, tendon="width", gainprm=[g["kp"]],
                      biastype="affine", biasprm=[0, -g["kp"], 0], ctrlrange=[-0.2, g["stroke"]],  # below 0: squeeze harder
                      forcerange=[-fmax, fmax])


def _brick(root: mjcf.RootElement, data: CellData, brick: BrickInstance) -> None:
    spec = data.brick_types[brick.brick_type]
    body = root.worldbody.add("body", name=brick.name, pos=brick.pose[:3], quat=brick.pose[3:])
    body.add("freejoint", name=brick.name)
    body.add("geom", name=brick.name, type="box", size=spec.half_size, mass=spec.mass,
             rgba=data.bricks["colours"][brick.colour], friction=data.bricks["friction"],
             solref=data.bricks["solref"], solimp=data.bricks["solimp"], **_BRICK)


def _pad_pairs(root: mjcf.RootElement, data: CellData, brick: BrickInstance) -> None:
    """Pad-brick contacts with friction damping b = pad_friction_damping / dt.

    MuJoCo's friction is a velocity-level constraint with damping b. When the arm
    carries a brick around a curve, the centripetal acceleration a the pads need
    makes the brick creep outwards at about a * (1/b - dt/2) (measured: 0.7 mm
    per 1 m/s transfer at the default b = 1/dt). b * dt = 1.8 cuts that ninefold;
    b * dt = 2 would cancel it but is the stability limit.
    """
    g = data.cell["gripper"]
    mu, torsion, rolling = g["pad_friction"]
    damping = g["pad_friction_damping"] / data.cell["physics"]["timestep"]
    for pad in PAD_GEOMS:
        root.contact.add("pair", geom1=pad, geom2=brick.name, condim=4,
                         friction=[mu, mu, torsion, rolling, rolling], solref=g["pad_solref"],
                         solimp=g["pad_solimp"], solreffriction=[-1.0, -damping])


def _camera(root: mjcf.RootElement, data: CellData) -> None:
    cam = data.cell["camera"]
    # MuJoCo cameras look along their -z; the default orientation looks straight
    # down with the image's right along world +x and its up along world +y.
    root.worldbody.add("camera", name=cam["name"], pos=cam["pos"], fovy=cam["fovy_deg"], mode="fixed")


def arm_joint_names(data: CellData) -> tuple[str, ...]:
    return tuple(j.name for j in data.joints)


__all__ = ["build_model", "TCP_SITE", "FINGER_JOINTS", "PAD_GEOMS", "GRIPPER_ACTUATOR"]
