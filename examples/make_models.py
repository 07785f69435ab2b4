"""Write the example robots as URDF and MJCF from one table each, so both files describe the
same rigid bodies (the tests check that Pinocchio and MuJoCo agree on them).

    python examples/make_models.py        # rewrites examples/*/<name>.urdf and .xml

Every link i is the body that joint i moves. Its frame sits at joint i, placed by ``origin`` in
the parent link's frame (the previous link unless ``parent`` names another) with no rotation;
``axis`` is the joint axis in that frame, ``kind`` the URDF joint type (revolute, continuous or
prismatic; MJCF: hinge or slide). Inertias are
those of solid cylinders (mass, radius, length along ``along``) about their centre, a
physically plausible choice for tubular links; the paper's arm uses its published J instead.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

HERE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class Link:
    name: str
    origin: tuple[float, float, float]  # joint position in the parent link frame
    axis: tuple[float, float, float]
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float]  # principal, along the link frame's axes
    tip: tuple[float, float, float]  # end of the drawn capsule (visual only)
    kind: str = "revolute"
    parent: int | None = None  # index of the parent link in the table (default: the previous one)
    joint: str | None = None  # joint name (default joint<i>)
    limit: tuple[float, float] = (-6.2832, 6.2832)  # position range (revolute, prismatic)


def cylinder(mass: float, radius: float, length: float, along: int) -> tuple[float, float, float]:
    axial = 0.5 * mass * radius**2
    transverse = mass * (3 * radius**2 + length**2) / 12
    return tuple(axial if k == along else transverse for k in range(3))


def paper_arm() -> list[Link]:
    """The paper's 2-DOF arm with the nominal masses m0 = (0.4, 1.2) kg (Table 2): l1 = 1 m,
    centres r1 = 0.5 m and r2 = 0.85 m along the links, J1 = J2 = 5 kg m^2 about the joint axes
    (z); gravity along -y. Only I_zz matters for the planar motion; I_xx = I_yy = J/2 (a disc)."""
    return [
        Link("link1", (0, 0, 0), (0, 0, 1), 0.4, (0.5, 0, 0), (2.5, 2.5, 5.0), (1.0, 0, 0)),
        Link("link2", (1.0, 0, 0), (0, 0, 1), 1.2, (0.85, 0, 0), (2.5, 2.5, 5.0), (1.7, 0, 0)),
    ]


def arm3() -> list[Link]:
    """A 3-DOF arm: base yaw (z), shoulder and elbow pitch (y); links 0.3 / 0.45 / 0.35 m."""
    return [
        Link("base_link", (0, 0, 0.05), (0, 0, 1), 3.0, (0, 0, 0.15), cylinder(3.0, 0.06, 0.30, 2), (0, 0, 0.3)),
        Link("upper_arm", (0, 0, 0.30), (0, 1, 0), 2.0, (0.225, 0, 0), cylinder(2.0, 0.045, 0.45, 0), (0.45, 0, 0)),
        Link("forearm", (0.45, 0, 0), (0, 1, 0), 1.0, (0.175, 0, 0), cylinder(1.0, 0.035, 0.35, 0), (0.35, 0, 0)),
    ]


def arm6() -> list[Link]:
    """A 6-DOF arm with a UR5-like layout and masses (about 17 kg moving): yaw, shoulder,
    elbow, three wrist joints (pitch, yaw, pitch)."""
    return [
        Link("shoulder_link", (0, 0, 0.089), (0, 0, 1), 3.7, (0, 0, 0.04), cylinder(3.7, 0.06, 0.12, 2), (0, 0, 0.08)),
        Link("upper_arm_link", (0, 0.136, 0.08), (0, 1, 0), 8.4, (0.2125, 0, 0), cylinder(8.4, 0.055, 0.425, 0),
             (0.425, 0, 0)),
        Link("forearm_link", (0.425, -0.12, 0), (0, 1, 0), 2.3, (0.196, 0, 0), cylinder(2.3, 0.04, 0.392, 0),
             (0.392, 0, 0)),
        Link("wrist1_link", (0.392, 0, 0), (0, 1, 0), 1.2, (0, 0.047, 0), cylinder(1.2, 0.04, 0.094, 1), (0, 0.094, 0)),
        Link("wrist2_link", (0, 0.094, 0), (0, 0, 1), 1.2, (0, 0, 0.047), cylinder(1.2, 0.04, 0.094, 2), (0, 0, 0.094)),
        Link("wrist3_link", (0, 0, 0.094), (0, 1, 0), 0.25, (0, 0.04, 0), cylinder(0.25, 0.035, 0.08, 1),
             (0, 0.08, 0)),
    ]


def arm6_continuous() -> list[Link]:
    """arm6 as many vendors describe such an arm: base and wrist joints ``continuous``."""
    return [replace(L, kind="continuous") if i in (0, 3, 4, 5) else L for i, L in enumerate(arm6())]


def arm7_gripper() -> list[Link]:
    """A 7-DOF arm (axes z, y, z, y, z, y, z; about 15 kg moving) with a two-finger gripper: two
    prismatic fingers on the hand, which configs lock (plant.locked_joints)."""
    return [
        Link("link1", (0, 0, 0.1), (0, 0, 1), 4.0, (0, 0, 0.15), cylinder(4.0, 0.06, 0.3, 2), (0, 0, 0.3)),
        Link("link2", (0, 0, 0.3), (0, 1, 0), 3.0, (0, 0, 0.15), cylinder(3.0, 0.05, 0.3, 2), (0, 0, 0.3)),
        Link("link3", (0, 0, 0.3), (0, 0, 1), 2.5, (0, 0, 0.15), cylinder(2.5, 0.05, 0.3, 2), (0, 0, 0.3)),
        Link("link4", (0, 0, 0.3), (0, 1, 0), 2.0, (0, 0, 0.125), cylinder(2.0, 0.045, 0.25, 2), (0, 0, 0.25)),
        Link("link5", (0, 0, 0.25), (0, 0, 1), 1.5, (0, 0, 0.1), cylinder(1.5, 0.04, 0.2, 2), (0, 0, 0.2)),
        Link("link6", (0, 0, 0.2), (0, 1, 0), 1.0, (0, 0, 0.05), cylinder(1.0, 0.04, 0.1, 2), (0, 0, 0.1)),
        Link("hand", (0, 0, 0.1), (0, 0, 1), 0.7, (0, 0, 0.03), cylinder(0.7, 0.04, 0.06, 2), (0, 0, 0.06)),
        Link("finger_left_link", (0, 0.02, 0.06), (0, 1, 0), 0.05, (0, 0, 0.02), cylinder(0.05, 0.008, 0.04, 2),
             (0, 0, 0.04), kind="prismatic", parent=6, joint="finger_left", limit=(0.0, 0.04)),
        Link("finger_right_link", (0, -0.02, 0.06), (0, -1, 0), 0.05, (0, 0, 0.02), cylinder(0.05, 0.008, 0.04, 2),
             (0, 0, 0.04), kind="prismatic", parent=6, joint="finger_right", limit=(0.0, 0.04)),
    ]


def _parent(links: list[Link], i: int) -> int | None:
    """Index of link i's parent (None: the world)."""
    L = links[i]
    return (i - 1 if i > 0 else None) if L.parent is None else L.parent


def _joint(L: Link, i: int) -> str:
    return L.joint or f"joint{i + 1}"


def _v(x) -> str:
    return " ".join(f"{c:.12g}" for c in x)


def urdf(name: str, links: list[Link]) -> str:
    out = ['<?xml version="1.0"?>', "<!-- generated by examples/make_models.py -->", f'<robot name="{name}">',
           '  <link name="world"/>']
    for k, L in enumerate(links):
        parent = "world" if _parent(links, k) is None else links[_parent(links, k)].name
        ixx, iyy, izz = L.inertia
        limit = ('    <limit effort="1000" velocity="20"/>' if L.kind == "continuous" else
                 f'    <limit lower="{L.limit[0]:.12g}" upper="{L.limit[1]:.12g}" effort="1000" velocity="20"/>')
        out += [
            f'  <link name="{L.name}">',
            "    <inertial>",
            f'      <origin xyz="{_v(L.com)}" rpy="0 0 0"/>',
            f'      <mass value="{L.mass:.12g}"/>',
            f'      <inertia ixx="{ixx:.12g}" iyy="{iyy:.12g}" izz="{izz:.12g}" ixy="0" ixz="0" iyz="0"/>',
            "    </inertial>",
            "  </link>",
            f'  <joint name="{_joint(L, k)}" type="{L.kind}">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{L.name}"/>',
            f'    <origin xyz="{_v(L.origin)}" rpy="0 0 0"/>',
            f'    <axis xyz="{_v(L.axis)}"/>',
            limit,
            "  </joint>",
        ]
    out.append("</robot>")
    return "\n".join(out) + "\n"


def mjcf(name: str, links: list[Link], gravity: tuple[float, float, float]) -> str:
    out = [
        "<!-- generated by examples/make_models.py -->",
        f'<mujoco model="{name}">',
        f'  <option integrator="RK4" timestep="1e-4" gravity="{_v(gravity)}">',
        '    <flag contact="disable"/>',
        "  </option>",
        "  <default>",
        '    <geom type="capsule" size="0.03" contype="0" conaffinity="0" rgba="0.4 0.6 0.8 1"/>',
        '    <joint type="hinge" limited="false" damping="0" armature="0"/>',
        "  </default>",
        "  <worldbody>",
    ]
    def body(k: int, indent: str) -> None:
        L = links[k]
        kind = "" if L.kind != "prismatic" else ' type="slide"'
        out.extend([
            f'{indent}<body name="{L.name}" pos="{_v(L.origin)}">',
            f'{indent}  <joint name="{_joint(L, k)}"{kind} axis="{_v(L.axis)}"/>',
            f'{indent}  <inertial pos="{_v(L.com)}" mass="{L.mass:.12g}" diaginertia="{_v(L.inertia)}"/>',
            f'{indent}  <geom fromto="0 0 0 {_v(L.tip)}"/>',
        ])
        for c in range(len(links)):
            if _parent(links, c) == k:
                body(c, indent + "  ")
        out.append(f"{indent}</body>")

    for k in range(len(links)):
        if _parent(links, k) is None:
            body(k, "    ")
    out += ["  </worldbody>", "  <actuator>"]
    out += [f'    <motor name="motor{i}" joint="{_joint(L, i - 1)}" gear="1"/>' for i, L in enumerate(links, start=1)]
    out += ["  </actuator>", "</mujoco>"]
    return "\n".join(out) + "\n"


ROBOTS = {
    "paper-arm": ("arm", paper_arm, (0.0, -9.8, 0.0)),
    "arm3": ("arm3", arm3, (0.0, 0.0, -9.81)),
    "arm6": ("arm6", arm6, (0.0, 0.0, -9.81)),
    "arm6-continuous": ("arm6c", arm6_continuous, (0.0, 0.0, -9.81)),
    "arm7-gripper": ("arm7", arm7_gripper, (0.0, 0.0, -9.81)),
}


def main() -> None:
    for folder, (stem, table, gravity) in ROBOTS.items():
        d = HERE / folder
        d.mkdir(exist_ok=True)
        (d / f"{stem}.urdf").write_text(urdf(stem, table()))
        (d / f"{stem}.xml").write_text(mjcf(stem, table(), gravity))
        print(f"wrote {d / stem}.urdf and .xml")


if __name__ == "__main__":
    main()
