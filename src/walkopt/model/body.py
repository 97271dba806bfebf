"""Planar 7-segment, 9-DOF walker: anthropometry (de Leva 1996) -> MJCF -> MuJoCo / MJX models.

Segments: HAT (head-arms-trunk) and, per leg, thigh, shank and foot, scaled from height H (m) and
mass M (kg); the paper's subject is 1.87 m, 81.9 kg (Endo & Herr, section II.A). The dynamics are
sagittal: root slides x and z, root pitch and all six leg hinges turn about the y axis. The legs sit
at y = -/+ LEG_Y_OFFSET (right/left) for drawing only; MuJoCo contacts, joint limits, damping,
armature and actuators are all absent (ground contact, soft limits and all actuation are forces
computed in JAX and applied through qfrc_applied / xfrc_applied).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import re
import sys
from importlib.resources import files

import mujoco

from walkopt.model.vocab import DEFAULT_DT as DEFAULT_TIMESTEP
from walkopt.model.vocab import DEFAULT_HEIGHT, DEFAULT_MASS, GRAVITY

# mujoco.mjx prints "Failed to import warp: No module named 'warp'" (and the same for mujoco_warp)
# on stdout when the optional GPU backend is absent; that is no error here. Anything else it
# prints goes on to stderr.
_ABSENT_BACKEND = re.compile(r"^Failed to import (mujoco_)?warp: No module named '[\w.]*warp'$")
_printed = io.StringIO()
with contextlib.redirect_stdout(_printed):
    from mujoco import mjx  # noqa: F401  (the model's one import of MJX: body.mjx)
for _line in _printed.getvalue().splitlines():
    if not _ABSENT_BACKEND.match(_line):
        print(_line, file=sys.stderr)

LEGS = ("r", "l")
SEGMENTS = ("hat", "thigh", "shank", "foot")
BODIES = ("hat",) + tuple(f"{s}_{leg}" for leg in LEGS for s in ("thigh", "shank", "foot"))
JOINTS = ("root_x", "root_z", "root_pitch") + tuple(
    f"{j}_{leg}" for leg in LEGS for j in ("hip", "knee", "ankle")
)
SITES = ("heel_r", "toe_r", "heel_l", "toe_l")

# Mean segment lengths of de Leva (1996, J Biomech 29:1223, Table 4, males) divided by the mean
# male stature 1741 mm: trunk SUPR-MIDH 531.9, head VERT-MIDG 203.3, upper arm SJC-EJC 281.7,
# forearm EJC-WJC 268.9, hand WJC-MET3 86.2, thigh HJC-KJC 422.2, shank KJC-AJC 434.0,
# foot HEEL-TTIP 258.1 mm.
LENGTH_FRACTION = {
    "Trunk": 0.3055,
    "Head": 0.1168,
    "Upper arm": 0.1618,
    "Forearm": 0.1545,
    "Hand": 0.0495,
    "Thigh": 0.2425,
    "Shank": 0.2493,
    "Foot": 0.1482,
}

# Foot geometry in the foot frame (origin at the ankle joint, x forward along the sole, z up).
# Ankle (lateral malleolus) height above the sole 0.039 H (Winter, Biomechanics and Motor Control
# of Human Movement, 4th ed., Fig. 4.1); heel contact 0.18 L_foot behind and ball (metatarsal
# heads) contact 0.57 L_foot ahead of the ankle, so heel-to-ball is 0.75 L_foot and the toe tip
# lies 0.82 L_foot ahead of the ankle.
ANKLE_HEIGHT_FRACTION = 0.039  # of H
HEEL_X_FRACTION = -0.18  # of L_foot
TOE_X_FRACTION = 0.57  # of L_foot

LEG_Y_OFFSET = 0.1  # m, lateral hip offset of each leg, drawing only

# Radius of gyration used for rotation about the mediolateral axis. de Leva's "sagittal" and
# "transverse" axes follow Zatsiorsky & Seluyanov: sagittal = anteroposterior axis (frontal-plane
# rotation), transverse = mediolateral axis (sagittal-plane rotation). The table's own numbers
# agree: the head (deeper than wide) has r_trans > r_sag, the trunk (wider than deep) r_sag >
# r_trans. Sagittal-plane motion therefore takes the "Rg Trans" column.
_RG_COLUMN = "Rg Trans"


@dataclasses.dataclass(frozen=True)
class Segment:
    """Rigid segment: mass (kg), length (m), COM from the proximal end (m), inertia (kg m^2).

    Proximal ends: HAT = hip joint centre (COM measured upward), thigh = hip, shank = knee (COM
    measured downward), foot = heel (COM measured forward along the heel-toe line). `inertia` is
    the moment of inertia about the COM for rotation in the sagittal plane.
    """

    name: str
    mass: float
    length: float
    com: float
    inertia: float


def _deleva_table() -> dict[str, tuple[float, float, float]]:
    """de Leva (1996) male rows: name -> (mass fraction, COM from proximal, r_g fraction)."""
    lines = (files("walkopt") / "data" / "deleva1996_male_segments.txt").read_text().splitlines()
    header = lines[0].split("\t")
    cols = [header.index(c) for c in ("Mass", "CM Long", _RG_COLUMN)]
    rows = (line.split("\t") for line in lines[1:] if line.strip())
    return {r[0]: tuple(float(r[c]) for c in cols) for r in rows}


DELEVA = _deleva_table()


def _part(row: str, height: float, mass: float) -> tuple[float, float, float, float]:
    """(mass kg, length m, COM from proximal m, inertia about COM kg m^2) of one de Leva segment.

    I = m (r_g L)^2 with r_g the radius-of-gyration fraction of the segment length L.
    """
    mass_frac, com_frac, rg_frac = DELEVA[row]
    length = LENGTH_FRACTION[row] * height
    m = mass_frac * mass
    return m, length, com_frac * length, m * (rg_frac * length) ** 2


def _hat(height: float, mass: float) -> Segment:
    """HAT = trunk + head + 2 arms, combined about the hip joint centre (parallel-axis theorem).

    Placement (upright posture, all parts on the trunk axis): the trunk runs from the hip joint
    centre (MIDH, z = 0) up to the suprasternale (SUPR, z = L_trunk); the head sits on top, its
    vertex at z = L_trunk + L_head and its MIDG end at the trunk top; each arm (upper arm, forearm,
    hand) hangs straight down from a shoulder at the trunk top. Every part hangs from its proximal
    end, so its COM lies at z_prox - c L. The HAT COM is z_c = sum(m_i z_i) / sum(m_i) and
    I = sum(I_i + m_i (z_i - z_c)^2). The HAT length is hip to vertex, L_trunk + L_head.
    """
    trunk_len = LENGTH_FRACTION["Trunk"] * height
    upper_arm_len = LENGTH_FRACTION["Upper arm"] * height
    forearm_len = LENGTH_FRACTION["Forearm"] * height
    head_len = LENGTH_FRACTION["Head"] * height
    layout = (  # (de Leva row, count, height of the proximal end above the hip)
        ("Trunk", 1, trunk_len),
        ("Head", 1, trunk_len + head_len),
        ("Upper arm", 2, trunk_len),
        ("Forearm", 2, trunk_len - upper_arm_len),
        ("Hand", 2, trunk_len - upper_arm_len - forearm_len),
    )
    parts = []
    for row, count, z_prox in layout:
        m, _, com, inertia = _part(row, height, mass)
        parts.append((count * m, z_prox - com, count * inertia))
    total = sum(m for m, _, _ in parts)
    z_com = sum(m * z for m, z, _ in parts) / total
    inertia = sum(i + m * (z - z_com) ** 2 for m, z, i in parts)
    return Segment("hat", total, trunk_len + head_len, z_com, inertia)


def segments(height: float = DEFAULT_HEIGHT, mass: float = DEFAULT_MASS) -> dict[str, Segment]:
    """Mass properties of the HAT, thigh, shank and foot for height (m) and mass (kg)."""
    if not (height > 0 and mass > 0):
        raise ValueError(f"height and mass must be positive, got {height} m, {mass} kg")
    limbs = {name: Segment(name, *_part(name.capitalize(), height, mass)) for name in SEGMENTS[1:]}
    return {"hat": _hat(height, mass)} | limbs


def standing_hip_height(height: float = DEFAULT_HEIGHT) -> float:
    """Hip joint centre above the sole with straight legs: L_thigh + L_shank + h_ankle (m)."""
    return (LENGTH_FRACTION["Thigh"] + LENGTH_FRACTION["Shank"] + ANKLE_HEIGHT_FRACTION) * height


def _v(*xs: float) -> str:
    """MJCF vector text."""
    return " ".join(f"{x:.9g}" for x in xs)


def _inertial(x: float, z: float, seg: Segment) -> str:
    """<inertial> element with the COM at (x, 0, z) and the sagittal inertia on all three axes."""
    i = seg.inertia
    return f'<inertial pos="{_v(x, 0, z)}" mass="{seg.mass:.9g}" diaginertia="{_v(i, i, i)}"/>'


def _leg(leg: str, seg: dict[str, Segment], height: float, y: float) -> str:
    """MJCF of one leg: thigh (frame at the hip) -> shank (knee) -> foot (ankle), with sites."""
    thigh, shank, foot = seg["thigh"], seg["shank"], seg["foot"]
    h_a = ANKLE_HEIGHT_FRACTION * height
    heel_x = HEEL_X_FRACTION * foot.length
    toe_x = TOE_X_FRACTION * foot.length
    return f"""
    <body name="thigh_{leg}" pos="{_v(0, y, 0)}">
      <joint name="hip_{leg}" type="hinge" axis="0 -1 0"/>
      {_inertial(0, -thigh.com, thigh)}
      <geom type="capsule" fromto="{_v(0, 0, 0, 0, 0, -thigh.length)}" size="0.06"/>
      <body name="shank_{leg}" pos="{_v(0, 0, -thigh.length)}">
        <joint name="knee_{leg}" type="hinge" axis="0 1 0"/>
        {_inertial(0, -shank.com, shank)}
        <geom type="capsule" fromto="{_v(0, 0, 0, 0, 0, -shank.length)}" size="0.045"/>
        <body name="foot_{leg}" pos="{_v(0, 0, -shank.length)}">
          <joint name="ankle_{leg}" type="hinge" axis="0 -1 0"/>
          {_inertial(heel_x + foot.com, -h_a, foot)}
          <geom type="capsule" fromto="{_v(0, 0, 0, heel_x, 0, -h_a)}" size="0.02"/>
          <geom type="capsule" fromto="{_v(0, 0, 0, toe_x, 0, -h_a)}" size="0.02"/>
          <geom type="capsule" fromto="{_v(heel_x, 0, -h_a, heel_x + foot.length, 0, -h_a)}"
                size="0.015"/>
          <site name="heel_{leg}" pos="{_v(heel_x, 0, -h_a)}" size="0.015"/>
          <site name="toe_{leg}" pos="{_v(toe_x, 0, -h_a)}" size="0.015"/>
        </body>
      </body>
    </body>"""


def mjcf(
    height: float = DEFAULT_HEIGHT, mass: float = DEFAULT_MASS, timestep: float = DEFAULT_TIMESTEP
) -> str:
    """MJCF text of the walker; the HAT frame origin is the hip joint centre, standing upright."""
    if not timestep > 0:
        raise ValueError(f"timestep must be positive, got {timestep} s")
    seg = segments(height, mass)
    hat = seg["hat"]
    trunk_len = LENGTH_FRACTION["Trunk"] * height
    head_radius = 0.5 * LENGTH_FRACTION["Head"] * height
    legs = "".join(
        _leg(leg, seg, height, y)
        for leg, y in zip(LEGS, (-LEG_Y_OFFSET, LEG_Y_OFFSET), strict=True)
    )
    return f"""<mujoco model="walkopt_walker">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{timestep:.9g}" integrator="Euler" gravity="{_v(0, 0, -GRAVITY)}">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.7 0.6 0.5 1"/>
  </default>
  <worldbody>
    <light pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" rgba="0.8 0.8 0.8 1"/>
    <body name="hat" pos="{_v(0, 0, standing_hip_height(height))}">
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_z" type="slide" axis="0 0 1"/>
      <joint name="root_pitch" type="hinge" axis="0 1 0"/>
      {_inertial(0, hat.com, hat)}
      <geom type="capsule" fromto="{_v(0, -LEG_Y_OFFSET, 0, 0, LEG_Y_OFFSET, 0)}" size="0.05"/>
      <geom type="capsule" fromto="{_v(0, 0, 0, 0, 0, trunk_len)}" size="0.12"/>
      <geom type="sphere" pos="{_v(0, 0, trunk_len + head_radius)}" size="{head_radius:.9g}"/>
{legs}
    </body>
  </worldbody>
</mujoco>
"""


def mj_model(
    height: float = DEFAULT_HEIGHT, mass: float = DEFAULT_MASS, timestep: float = DEFAULT_TIMESTEP
) -> mujoco.MjModel:
    """Compiled MuJoCo model of the walker."""
    return mujoco.MjModel.from_xml_string(mjcf(height, mass, timestep))
