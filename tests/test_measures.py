"""The seventeen measures: hand-computed signals, frames, signs and missing inputs (the signals'
compiled loops and their numpy forms both: the jit_mode fixture)."""

from __future__ import annotations

import numpy as np
import pytest

from injurycli import InjuryError, score_arrays
from injurycli.core import catalogue
from injurycli.core.errors import InputArrayError
from injurycli.core.window import window_max

G = 9.80665
DT = 1e-4
N = 601  # 60 ms at 10 kHz


def qmul(p, q):
    """Hamilton product of wxyz quaternions (rows)."""
    pw, px, py, pz = np.moveaxis(np.atleast_2d(p), -1, 0)
    qw, qx, qy, qz = np.moveaxis(np.atleast_2d(q), -1, 0)
    return np.stack([pw * qw - px * qx - py * qy - pz * qz,
                     pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx,
                     pw * qz + px * qy - py * qx + pz * qw], axis=-1)


def matrix(q):
    """Rotation matrix of one wxyz unit quaternion (textbook formula)."""
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def axis_angle(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def pulse(level, start=200, length=101):
    """Per-sample profile: ``level`` over samples [start, start + length), 0 elsewhere."""
    p = np.zeros(N)
    p[start:start + length] = level
    return p


def plateau_measure(level, window, iarv):
    """D of a plateau at ``level`` lasting 10 ms (longer than the window)."""
    assert window <= 0.010
    return level / iarv


@pytest.fixture
def time():
    return np.arange(N) * DT


def test_accelerations_in_g_for_head_chest_pelvis_and_feet(time, jit_mode):
    segs = {role: {"acceleration": np.outer(pulse(level * G), [0.6, 0.0, 0.8])}
            for role, level in (("head", 80.0), ("chest", 30.0), ("pelvis", 65.0),
                                ("foot_l", 75.0), ("foot_r", 15.0))}
    r = score_arrays(time, segs)
    assert r.measures["D_C"].value == pytest.approx(30 / 60, rel=1e-12)
    assert r.measures["D_C"].peak == pytest.approx(30.0, rel=1e-12)
    assert r.measures["D_PE"].value == pytest.approx(65 / 130, rel=1e-12)
    assert r.measures["D_PL"].value == pytest.approx(75 / 150, rel=1e-12)
    assert r.measures["D_PR"].value == pytest.approx(15 / 150, rel=1e-12)
    # 80 g held 10 ms (with one-step ramps): HIC15 covers the 10 ms plateau and
    # the ramps; the plateau alone gives 80^2.5 * 0.010.
    assert r.measures["D_H"].peak >= 80 ** 2.5 * 0.010
    assert r.measures["D_H"].value == pytest.approx(r.measures["D_H"].peak / 700)
    assert r.measures["D_H"].unit == "HIC" and r.measures["D_C"].unit == "g"


def test_kinematic_accelerations_are_made_proper(time):
    # A body at rest: kinematic acceleration 0 reads +1 g up as proper acceleration.
    rest = {"chest": {"acceleration": np.zeros((N, 3))}}
    r = score_arrays(time, rest, acceleration="kinematic", gravity=(0, 0, -G))
    assert r.measures["D_C"].peak == pytest.approx(1.0, rel=1e-12)
    # Free fall: kinematic -g reads 0.
    fall = {"chest": {"acceleration": np.tile([0, 0, -G], (N, 1))}}
    r = score_arrays(time, fall, acceleration="kinematic", gravity=(0, 0, -G))
    assert r.measures["D_C"].peak == pytest.approx(0.0, abs=1e-12)


def femur_inputs(q, u_local, a_world, mass=7.0):
    return {"acceleration": a_world, "orientation": np.tile(q, (N, 1)),
            "mass": mass, "long_axis": u_local}


def test_femur_and_tibia_by_hand(time, jit_mode):
    # Identity orientation, bone along local y; acceleration 100 g along y and
    # 40 g along x: axial = m * 100 g, planar = m * 40 g.
    a = np.outer(pulse(1.0), [40 * G, 100 * G, 0.0])
    seg = femur_inputs([1, 0, 0, 0], [0, 2.0, 0], a)
    r = score_arrays(time, {"upper_leg_l": seg, "lower_leg_r": dict(seg, mass=3.0)})
    assert r.measures["D_FAL"].peak == pytest.approx(7.0 * 100 * G / 1e3, rel=1e-12)
    assert r.measures["D_FPL"].peak == pytest.approx(7.0 * 40 * G / 1e3, rel=1e-12)
    assert r.measures["D_FAL"].value == pytest.approx(7.0 * 100 * G / 1e3 / 9.1, rel=1e-12)
    assert r.measures["D_TR"].value == pytest.approx(3.0 * 100 * G / 1e3 / 8.0, rel=1e-12)
    assert r.measures["D_FAR"].reason == "no segment upper_leg_r in schema"


def test_same_situation_in_a_rotated_segment_frame_and_either_quaternion_order(time, jit_mode):
    rng = np.random.default_rng(1)
    a = rng.normal(0, 300, (N, 3))
    q = axis_angle(rng.normal(size=3), 1.1)
    u = rng.normal(size=3)
    u_world = matrix(q) @ u
    # Independent answer: project the world acceleration on the world bone axis.
    axial = 7.0 * np.abs(a @ u_world / np.linalg.norm(u_world)) / 1e3
    base = score_arrays(time, {"upper_leg_l": femur_inputs(q, u, a)})

    # The same bone described in a segment frame turned by p: orientation q p,
    # axis p^-1 u p.
    p = axis_angle([0.3, -1, 0.2], 2.0)
    p_inv = p * [1, -1, -1, -1]
    q2 = qmul(q, p)[0]
    u2 = matrix(p_inv) @ u
    turned = score_arrays(time, {"upper_leg_l": femur_inputs(q2, u2, a)})
    # The same data with xyzw quaternions.
    xyzw = score_arrays(time, {"upper_leg_l": femur_inputs(q[[1, 2, 3, 0]], u, a)},
                        quaternion="xyzw")
    # A quaternion and its negative are the same rotation.
    negated = score_arrays(time, {"upper_leg_l": femur_inputs(-q, u, a)})
    for r in (base, turned, xyzw, negated):
        for mid in ("D_FAL", "D_FPL"):
            assert r.measures[mid].value == pytest.approx(base.measures[mid].value, rel=1e-9)
    # The tibia, the same way.
    tibia = [score_arrays(time, {"lower_leg_r": dict(femur_inputs(qq, uu, a), mass=3.0)},
                          quaternion=order).measures["D_TR"]
             for qq, uu, order in ((q, u, "wxyz"), (q2, u2, "wxyz"), (q[[1, 2, 3, 0]], u, "xyzw"))]
    expected = window_max(time, 3.0 * np.abs(a @ u_world / np.linalg.norm(u_world)) / 1e3, 0.010)
    for m in tibia:
        assert m.peak == pytest.approx(expected.average, rel=1e-9)
    assert base.measures["D_FAL"].peak == pytest.approx(
        window_max(time, axial, 0.010).average, rel=1e-9)


def neck_case(time, on_head, on_chest, q_head=(1, 0, 0, 0), axis=(0, 1, 0)):
    segs = {"head": {"acceleration": np.zeros((N, 3)), "orientation": np.tile(q_head, (N, 1))},
            "chest": {"acceleration": np.zeros((N, 3))}}
    joints = {"neck": {"force_on_child": on_head, "force_on_parent": on_chest, "axis": axis}}
    return score_arrays(time, segs, joints)


def test_neck_compression_pushes_the_head_away_from_the_chest(time, jit_mode):
    # Head frame: identity; the neck's Y axis (chest -> head) is world +y.
    f = np.outer(pulse(2000.0, length=400), [0, 1, 0])  # 2 kN for 40 ms
    r = neck_case(time, on_head=f, on_chest=-f)
    # Compression: both terms count, 2 + 2 kN (the paper's double counting).
    assert r.measures["D_NC"].peak == pytest.approx(4.0, rel=1e-12)
    assert r.measures["D_NC"].value == pytest.approx(4.0 / 4.0, rel=1e-12)
    assert r.measures["D_NT"].peak == pytest.approx(0.0, abs=1e-12)
    # Tension: the neck pulls the head towards the chest.
    r = neck_case(time, on_head=-f, on_chest=f)
    assert r.measures["D_NT"].peak == pytest.approx(4.0, rel=1e-12)
    assert r.measures["D_NT"].value == pytest.approx(4.0 / 3.3, rel=1e-12)
    assert r.measures["D_NC"].peak == pytest.approx(0.0, abs=1e-12)


def test_neck_axis_follows_the_head_orientation_and_frames_agree(time, jit_mode):
    # The character lies on its back: head frame turned so local y is world +z.
    q = axis_angle([1, 0, 0], np.pi / 2)
    assert np.allclose(matrix(q) @ [0, 1, 0], [0, 0, 1])
    f = np.outer(pulse(1500.0, length=400), [0, 0, 1])
    r = neck_case(time, on_head=f, on_chest=-f, q_head=q)
    assert r.measures["D_NC"].peak == pytest.approx(3.0, rel=1e-12)
    # Same in xyzw order and with the axis given in world coordinates.
    segs = {"head": {"acceleration": np.zeros((N, 3)), "orientation": np.tile(q[[1, 2, 3, 0]], (N, 1))}}
    r2 = score_arrays(time, segs, {"neck": {"force_on_child": f, "force_on_parent": -f}},
                      quaternion="xyzw")
    r3 = score_arrays(time, segs, {"neck": {"force_on_child": f, "force_on_parent": -f,
                                            "axis_world": np.tile([0, 0, 5.0], (N, 1))}},
                      quaternion="xyzw")
    assert r2.measures["D_NC"].value == pytest.approx(r.measures["D_NC"].value, rel=1e-12)
    assert r3.measures["D_NC"].value == pytest.approx(r.measures["D_NC"].value, rel=1e-12)


def test_neck_in_a_turned_head_frame_with_the_axis_turned_back(time, jit_mode):
    # Head upright (neck axis world +z), forces with a sideways part. Describing the
    # head in a frame turned by p (orientation q p, axis p^-1 y) changes nothing.
    rng = np.random.default_rng(4)
    q = axis_angle([1, 0, 0], np.pi / 2)               # local y -> world z
    on_head = np.outer(pulse(1.0, length=400), [300.0, -200.0, 2500.0])
    on_chest = -1.3 * on_head + rng.normal(0, 50, (N, 3))
    y_world = matrix(q) @ [0, 1, 0]
    proj_h, proj_c = on_head @ y_world / 1e3, on_chest @ y_world / 1e3
    compression = np.maximum(proj_h, 0) - np.minimum(proj_c, 0)
    tension = np.maximum(proj_c, 0) - np.minimum(proj_h, 0)
    p = axis_angle(rng.normal(size=3), 0.9)
    q_turned = qmul(q, p)[0]
    axis_turned = matrix(p * [1, -1, -1, -1]) @ [0, 1, 0]
    for quat, axis, order in ((q, [0, 1, 0], "wxyz"), (q_turned, axis_turned, "wxyz"),
                              (q_turned[[1, 2, 3, 0]], axis_turned, "xyzw")):
        segs = {"head": {"acceleration": np.zeros((N, 3)), "orientation": np.tile(quat, (N, 1))},
                "chest": {"acceleration": np.zeros((N, 3))}}
        r = score_arrays(time, segs, {"neck": {"force_on_child": on_head, "force_on_parent": on_chest,
                                               "axis": axis}}, quaternion=order)
        assert r.measures["D_NC"].peak == pytest.approx(window_max(time, compression, 0.030).average, rel=1e-9)
        assert r.measures["D_NT"].peak == pytest.approx(window_max(time, tension, 0.035).average, rel=1e-9)


def test_neck_axis_in_the_parent_frame(time, jit_mode):
    q = axis_angle([0, 0, 1], np.pi / 2)  # chest frame: local x is world y
    f = np.outer(pulse(1000.0, length=400), [0, 1, 0])
    segs = {"head": {"acceleration": np.zeros((N, 3))},
            "chest": {"acceleration": np.zeros((N, 3)), "orientation": np.tile(q, (N, 1))}}
    joints = {"neck": {"force_on_child": f, "force_on_parent": -f, "axis": [1, 0, 0],
                       "axis_frame": "parent"}}
    r = score_arrays(time, segs, joints)
    assert r.measures["D_NC"].peak == pytest.approx(2.0, rel=1e-12)


def test_wrist_and_ankle_sum_both_sides_and_one_side_is_assumed(time, jit_mode):
    f = np.outer(pulse(3000.0), [0.0, 0.6, 0.8])  # |f| = 3 kN
    joints = {"wrist_l": {"force_on_child": f, "force_on_parent": -f},
              "ankle_r": {"force_on_child": f}}
    segs = {r: {"acceleration": np.zeros((N, 3))}
            for r in ("lower_arm_l", "hand_l", "lower_leg_r", "foot_r")}
    r = score_arrays(time, segs, joints)
    assert r.measures["D_WL"].peak == pytest.approx(6.0, rel=1e-12)
    assert r.measures["D_WL"].value == pytest.approx(6.0 / 8.0, rel=1e-12)
    assert r.measures["D_AR"].peak == pytest.approx(6.0, rel=1e-12)
    assert any("ankle_r" in n and "Newton" in n for n in r.measures["D_AR"].notes)
    assert any("ankle_r" in w for w in r.warnings)
    assert not r.measures["D_WL"].notes
    assert r.measures["D_WR"].reason == "no segment lower_arm_r in schema"


def test_unavailable_measures_say_why(time):
    z = np.zeros((N, 3))
    segs = {"upper_leg_l": {"acceleration": z, "orientation": np.tile([1, 0, 0, 0], (N, 1)),
                            "long_axis": [0, 0, 1]},
            "upper_leg_r": {"acceleration": z, "mass": 7.0, "long_axis": [0, 0, 1]},
            "lower_leg_l": {"acceleration": z, "mass": 3.0,
                            "orientation": np.tile([1, 0, 0, 0], (N, 1))},
            "head": {"acceleration": z}, "chest": {"acceleration": z},
            "hand_l": {"acceleration": z}, "lower_arm_l": {"acceleration": z}}
    r = score_arrays(time, segs, {"neck": {"force_on_child": z}})
    assert r.measures["D_FAL"].reason == "no mass for segment upper_leg_l"
    assert r.measures["D_FAR"].reason == "no orientation for segment upper_leg_r"
    assert r.measures["D_TL"].reason == "no long axis for segment lower_leg_l"
    assert "no orientation for segment head" in r.measures["D_NC"].reason
    assert r.measures["D_WL"].reason == "no joint wrist_l in schema"
    assert r.measures["D_H"].available and r.measures["D_C"].available
    with pytest.raises(InjuryError, match="not available"):
        score_arrays(time, segs, require_all=True)


@pytest.mark.parametrize("iarv", [0.5, 3.0, 60.0, 250.0])
def test_a_measure_is_inversely_proportional_to_its_iarv(time, iarv):
    rng = np.random.default_rng(int(iarv * 10))
    a = rng.normal(0, 40 * G, (N, 3))
    segs = {"chest": {"acceleration": a}, "head": {"acceleration": a}}
    base = score_arrays(time, segs)
    r = score_arrays(time, segs, criteria={"D_C": {"iarv": iarv}, "D_H": {"iarv": iarv}})
    for mid, default in (("D_C", 60.0), ("D_H", 700.0)):
        assert r.measures[mid].value == pytest.approx(base.measures[mid].value * default / iarv, rel=1e-12)
        assert r.measures[mid].peak == base.measures[mid].peak


def test_overrides_and_disabling(time):
    segs = {"chest": {"acceleration": np.outer(pulse(30 * G), [1, 0, 0])},
            "pelvis": {"acceleration": np.outer(pulse(65 * G), [1, 0, 0])}}
    r = score_arrays(time, segs, criteria={"D_C": {"iarv": 75, "window": 0.005},
                                           "D_PE": {"enabled": False}})
    assert r.measures["D_C"].value == pytest.approx(30 / 75, rel=1e-12)
    assert r.measures["D_C"].window_length == 0.005
    w = r.measures["D_C"].window
    assert w[1] - w[0] == pytest.approx(0.005)
    assert not r.measures["D_PE"].available
    assert r.measures["D_PE"].reason == "disabled in criteria"
    assert r.aggregates["mean"] == pytest.approx(30 / 75, rel=1e-12)
    # Disabled measures do not trip require_all; missing ones do.
    with pytest.raises(InjuryError):
        score_arrays(time, segs, criteria={"D_PE": {"enabled": False}}, require_all=True)


def test_short_log_warns(time):
    t = time[:21]  # 2 ms
    r = score_arrays(t, {"chest": {"acceleration": np.tile([0, 0, 40 * G], (21, 1))}})
    # 3 ms window over a 2 ms log at 40 g: 40 * 2 / 3.
    assert r.measures["D_C"].peak == pytest.approx(40 * 0.002 / 0.003, rel=1e-12)
    assert any("D_C" in w and "shorter than" in w for w in r.warnings)


def test_bad_arrays_name_the_field(time):
    with pytest.raises(InputArrayError, match="segments.chest.acceleration"):
        score_arrays(time, {"chest": {"acceleration": np.zeros((N, 2))}})
    bad = np.zeros((N, 3))
    bad[17, 1] = np.nan
    with pytest.raises(InputArrayError, match=r"sample 17 \(t = 0.0017 s\)"):
        score_arrays(time, {"chest": {"acceleration": bad}})
    with pytest.raises(InputArrayError, match="segments.elbow"):
        score_arrays(time, {"elbow": {"acceleration": bad}})
    with pytest.raises(InputArrayError, match="joints.neck"):
        score_arrays(time, {}, {"neck": {}})


def test_every_measure_in_the_report_in_table_order(time):
    r = score_arrays(time, {})
    assert list(r.measures) == list(catalogue.ids())
    assert r.value is None and all(v is None for v in r.regions.values())


@pytest.mark.parametrize("width", [3, 4])
def test_row_norm_is_numpy_norm_to_the_last_bit(width, jit_mode):
    """The column-at-a-time row length equals numpy.linalg.norm(axis=1) bit for bit, at every scale."""
    from injurycli.core.rotation import row_norm

    rng = np.random.default_rng(width)
    for scale in (1e-150, 1e-8, 1.0, 3.7, 1e8, 1e150):
        a = rng.normal(size=(997, width)) * scale * rng.choice([1e-3, 1.0, 1e3], size=(997, width))
        a[::7, 0] = 0.0
        assert np.array_equal(row_norm(a), np.linalg.norm(a, axis=1))
    assert np.array_equal(row_norm(np.zeros((0, width))), np.zeros(0))


@pytest.mark.parametrize("width", range(1, 9))
def test_row_norm_s_compiled_loop_is_its_numpy_form_bit_for_bit(width, jit_mode, monkeypatch):
    from injurycli.core.rotation import row_norm

    rng = np.random.default_rng(width)
    for rows in (1, 5, 1000, 1500, 6000):
        a = rng.normal(size=(rows, width)) * 10.0 ** rng.uniform(-160, 160, size=(rows, width))
        a[rng.random((rows, width)) < 0.1] = 0.0
        views = (a, np.asfortranarray(a), a[::-1], np.repeat(a, 2, axis=1)[:, ::2])
        with np.errstate(over="ignore"):  # squares past 1e308: inf both ways
            monkeypatch.setenv("INJURYCLI_JIT", "0")
            expected = [row_norm(v) for v in views]
            monkeypatch.setenv("INJURYCLI_JIT", "1" if jit_mode == "numba" else "0")
            for v, e in zip(views, expected):
                assert row_norm(v).tobytes() == e.tobytes()


AXES = [(0.0, 0.0, 1.0), (0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.9984603532054123, 0.055470019622522855),
        (-0.6, 0.0, 0.8), (0.48, -0.6, 0.64)]


def random_character(seed, n, order, axis_world, frame, one_sided):
    """Every measure's inputs, random: quaternions within the check's 1 % of unit length (some
    axis-aligned, some with zero components), accelerations and forces with zero rows and components, axes from AXES."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q[rng.random((n, 4)) < 0.1] = 0.0
    q[np.all(q == 0, axis=1)] = [1.0, 0.0, 0.0, 0.0]
    q *= rng.uniform(0.991, 1.009, size=(n, 1)) / np.linalg.norm(q, axis=1, keepdims=True)  # the check's 1 %
    q[rng.random(n) < 0.2] = [0.0, 0.0, 0.0, 1.005]

    def series(scale):
        x = rng.normal(0, scale, (n, 3))
        x[rng.random((n, 3)) < 0.15] = 0.0
        x[rng.random(n) < 0.05] = 0.0
        return x

    segments = {}
    for k, role in enumerate(("head", "chest", "pelvis", "foot_l", "foot_r", "upper_leg_l", "upper_leg_r",
                              "lower_leg_l", "lower_leg_r", "lower_arm_l", "hand_l", "lower_arm_r", "hand_r")):
        quats = np.roll(q, k, axis=0)
        segments[role] = {"acceleration": series(400.0), "orientation": quats if order == "wxyz" else quats[:, [1, 2, 3, 0]],
                          "mass": float(rng.uniform(0.2, 9.0)), "long_axis": AXES[k % len(AXES)]}
    joints = {role: {"force_on_parent": series(2000.0), "force_on_child": series(2000.0)}
              for role in ("wrist_l", "wrist_r", "ankle_l", "ankle_r")}
    joints["neck"] = {"force_on_child": series(3000.0), "axis": AXES[seed % len(AXES)], "axis_frame": frame}
    if not one_sided:
        joints["neck"]["force_on_parent"] = series(3000.0)
    if axis_world:
        joints["neck"]["axis_world"] = rng.normal(size=(n, 3))
    del joints["ankle_r"]["force_on_parent"]
    return np.arange(n) * 1e-4, segments, joints


@pytest.mark.parametrize("order", ["wxyz", "xyzw"])
@pytest.mark.parametrize("axis_world, frame, one_sided", [(False, "child", False), (False, "parent", True),
                                                          (True, "child", False)])
def test_every_signal_s_compiled_loop_is_its_numpy_form_bit_for_bit(jit_mode, monkeypatch, order, axis_world,
                                                                     frame, one_sided):
    from injurycli.core.character import character_arrays
    from injurycli.core.measures import BUILTIN

    for seed, n in enumerate((2, 3, 17, 1025, 1400, 5000)):
        t, segments, joints = random_character(seed, n, order, axis_world, frame, one_sided)

        def signals(mode):
            monkeypatch.setenv("INJURYCLI_JIT", mode)
            ch = character_arrays(t, segments, joints, quaternion=order)
            return {m.id: m.signal(ch) for m in BUILTIN}

        expected, found = signals("0"), signals("1" if jit_mode == "numba" else "0")
        for mid, v in expected.items():
            assert v.dtype == found[mid].dtype and v.tobytes() == found[mid].tobytes(), mid
        monkeypatch.setenv("INJURYCLI_JIT", "1" if jit_mode == "numba" else "0")


def test_a_needs_check_leaves_the_orientation_to_be_normalised(jit_mode):
    from injurycli.core.character import Deferred, character_arrays
    from injurycli.core.measures import BUILTIN

    t, segments, joints = random_character(3, 50, "wxyz", False, "child", False)
    ch = character_arrays(t, segments, joints)
    for m in BUILTIN:
        assert m.needs.missing(ch) is None
    assert all(isinstance(seg.__dict__["_orientation"], Deferred) for seg in ch.segments.values())
    for m in BUILTIN:
        m.signal(ch)
    rotated = {"upper_leg_l", "upper_leg_r", "lower_leg_l", "lower_leg_r", "head"}
    for role, seg in ch.segments.items():  # the loops divide the quaternions as they read them
        assert isinstance(seg.__dict__["_orientation"], Deferred) == (jit_mode == "numba" or role not in rotated)
    q = segments["head"]["orientation"]
    assert np.array_equal(ch.segments["head"].orientation, q / np.linalg.norm(q, axis=1, keepdims=True))
