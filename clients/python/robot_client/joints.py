"""The HOAP-2's 25 joints in wire order, with their limits (radians, inclusive).

The table is docs/protocol.md's; tests/test_wire.py checks it against the document, and the
Rust test proto/tests/protocol_doc.rs checks the document against the server.
"""

JOINT_COUNT = 25

#: (name, min_rad, max_rad) per joint, in the order of every joint vector on the wire.
JOINTS = (
    ("body_joint_1", -0.017453, 1.5708),
    ("lleg_joint_1", -0.541052, 1.58825),
    ("lleg_joint_2", -0.36652, 0.541052),
    ("lleg_joint_3", -1.43117, 1.23918),
    ("lleg_joint_4", -0.017453, 2.26893),
    ("lleg_joint_5", -1.06465, 1.06465),
    ("lleg_joint_6", -0.43633, 0.43633),
    ("rleg_joint_1", -1.58825, 0.541052),
    ("rleg_joint_2", -0.541052, 0.36652),
    ("rleg_joint_3", -1.43117, 1.23918),
    ("rleg_joint_4", -0.017453, 2.26893),
    ("rleg_joint_5", -1.06465, 1.06465),
    ("rleg_joint_6", -0.43633, 0.43633),
    ("larm_joint_1", -1.5882, 2.6354),
    ("larm_joint_2", -0.0175, 1.6755),
    ("larm_joint_3", -1.5882, 1.5882),
    ("larm_joint_4", -2.0071, 0.01745),
    ("larm_joint_5", -1.0472, 1.0472),
    ("rarm_joint_1", -1.5882, 2.6354),
    ("rarm_joint_2", -1.6755, 0.0175),
    ("rarm_joint_3", -1.5882, 1.5882),
    ("rarm_joint_4", -2.0071, 0.01745),
    ("rarm_joint_5", -1.0472, 1.0472),
    ("head_joint_1", -1.0472, 1.0472),
    ("head_joint_2", -0.2618, 1.0472),
)

NAMES = tuple(name for name, _, _ in JOINTS)


def index(name):
    """The wire index of the joint called `name` (ValueError if there is none)."""
    try:
        return NAMES.index(name)
    except ValueError:
        raise ValueError(f"no HOAP-2 joint is called {name!r}; the joints are {', '.join(NAMES)}") from None


def check_targets(target_rad):
    """Raises ValueError naming the first joint whose target is not finite or out of limits."""
    if len(target_rad) != JOINT_COUNT:
        raise ValueError(f"a joint vector has {JOINT_COUNT} values, not {len(target_rad)}")
    for (name, lo, hi), value in zip(JOINTS, target_rad):
        # NaN fails both comparisons, so it is refused here too.
        if not lo <= value <= hi:
            raise ValueError(f"{name} target {value} rad is outside its limits [{lo}, {hi}]")


def clamped(target_rad):
    """`target_rad` with every value moved into its joint's limits."""
    return [min(max(v, lo), hi) for (_, lo, hi), v in zip(JOINTS, target_rad)]
