"""Nij, BrIC and the tibia index scored from logs: joint moments and head angular velocity
in the layout, the loads taken in the neck's and the tibia's own frames (hand calculations),
the crash measures overridable in a schema and present in every output format."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest

from injurycli import score_arrays
from injurycli.api import add_assessments
from injurycli.core import catalogue
from injurycli.core.crash import BRIC_CRITICAL, NIJ_INTERCEPTS, OC_OFFSET, TIBIA_CRITICAL, nij_series
from injurycli.core.rotation import rotate
from injurycli.files.schema import bundled_schemas
from logmaker import write_h5

N = 41
DT = 1e-4
T = np.arange(N) * DT
SOME_TURN = np.array([0.8, 0.2, -0.4, 0.4]) / np.linalg.norm([0.8, 0.2, -0.4, 0.4])  # wxyz, no axis special


def tile(q: np.ndarray) -> np.ndarray:
    return np.tile(q, (N, 1))


def neck_loads(q: np.ndarray, samples: dict[int, tuple[float, float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """World-frame force and moment on the head that are (Fx, Fz, My) in the neck frame:
    the neck's Y axis is the head's local Y, forward its local X, the lateral axis
    Y x X = -Z (local); Fz > 0 tension pulls the head along -Y."""
    f_local, m_local = np.zeros((N, 3)), np.zeros((N, 3))
    for k, (fx, fz, my) in samples.items():
        f_local[k] = (fx, -fz, 0.0)
        m_local[k] = (0.0, 0.0, -my)
    return rotate(tile(q), f_local), rotate(tile(q), m_local)


ANATOMICAL = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
"""The head's anatomical axes (rows x anterior, y lateral, z along the neck) in its body frame
for the default neck (axis local Y, forward local X): y = z x x = -Z."""


def head_and_neck(q: np.ndarray, samples: dict, omega: np.ndarray | None = None) -> tuple[dict, dict]:
    """A head at orientation ``q`` (its neck the default one) with the neck loads of
    :func:`neck_loads` and an angular velocity ``omega`` (N, 3) given about its anatomical axes."""
    head = {"acceleration": np.zeros((N, 3)), "orientation": tile(q)}
    if omega is not None:
        head["angular_velocity"] = rotate(tile(q), omega @ ANATOMICAL)
    force, moment = neck_loads(q, samples)
    segs = {"head": head, "chest": {"acceleration": np.zeros((N, 3))}}
    return segs, {"neck": {"force_on_child": force, "moment_on_child": moment}}


def nij_by_hand(fx: float, fz: float, my: float) -> float:
    moc = my - 0.01778 * fx
    f = fz / 6806 if fz >= 0 else -fz / 6160
    m = moc / 310 if moc >= 0 else -moc / 135
    return f + m


@pytest.mark.parametrize("q", [np.array([1.0, 0, 0, 0]), SOME_TURN])
def test_nij_reference_example_from_a_log_in_the_neck_frame(q):
    segs, joints = head_and_neck(q, {20: (1000.0, 3000.0, -40.0)})
    r = score_arrays(T, segs, joints, extra=["crash"])
    m = r.measures["NIJ"]
    assert m.peak == pytest.approx(3000 / 6806 + (40 + 17.78) / 135, rel=1e-12)
    assert round(m.peak, 3) == 0.869 and m.window == (T[20], T[20]) and m.value == pytest.approx(m.peak)
    assert r.aggregates == score_arrays(T, segs, joints).aggregates  # left out of the aggregates


def test_the_four_nij_modes_by_hand():
    modes = {5: (0.0, 2000.0, 100.0), 10: (500.0, 1500.0, -60.0),    # tension-flexion, tension-extension
             15: (-800.0, -4000.0, 50.0), 20: (300.0, -2500.0, -30.0)}  # compression-flexion, -extension
    fx, fz, my = (np.array([v[i] for v in modes.values()]) for i in range(3))
    series, moc = nij_series(fx, fz, my)
    assert series.tolist() == pytest.approx([nij_by_hand(*v) for v in modes.values()], rel=1e-12)
    assert moc.tolist() == pytest.approx((my - OC_OFFSET * fx).tolist(), rel=1e-12)
    assert NIJ_INTERCEPTS == {"tension": 6806.0, "compression": 6160.0, "flexion": 310.0, "extension": 135.0}
    for k, v in modes.items():  # each alone in a log: its own value
        segs, joints = head_and_neck(SOME_TURN, {k: v})
        assert score_arrays(T, segs, joints, extra=["crash"]).measures["NIJ"].peak == pytest.approx(
            nij_by_hand(*v), rel=1e-12)


def test_a_forward_axis_in_the_schema_turns_the_neck_frame():
    # the head's anterior direction is its local Z here, not X: the same loads in that frame
    q = SOME_TURN
    f_local, m_local = np.zeros((N, 3)), np.zeros((N, 3))
    f_local[7] = (0.0, -3000.0, 1000.0)          # Fz tension 3 kN, Fx 1 kN along local Z
    lateral = np.cross([0, 1.0, 0], [0, 0, 1.0])  # Y x forward = +X
    m_local[7] = -40.0 * lateral
    segs = {"head": {"acceleration": np.zeros((N, 3)), "orientation": tile(q)},
            "chest": {"acceleration": np.zeros((N, 3))}}
    joints = {"neck": {"force_on_child": rotate(tile(q), f_local), "moment_on_child": rotate(tile(q), m_local),
                       "forward": [0, 0, 1.0]}}
    assert round(score_arrays(T, segs, joints, extra=["crash"]).measures["NIJ"].peak, 3) == 0.869


@pytest.mark.parametrize("q", [np.array([1.0, 0, 0, 0]), SOME_TURN])
def test_bric_reference_example_in_the_head_frame(q):
    omega = np.zeros((N, 3))
    omega[10] = (BRIC_CRITICAL[0] / 2, 0, 0)
    omega[30] = (0, -BRIC_CRITICAL[1] / 2, BRIC_CRITICAL[2] / 2)
    segs, joints = head_and_neck(q, {}, omega)
    m = score_arrays(T, segs, joints, extra=["crash"]).measures["BRIC"]
    assert m.peak == pytest.approx(math.sqrt(3) / 2, rel=1e-12) and round(m.peak, 6) == 0.866025
    assert m.window == (T[30], T[30])  # BrIC of the record reaches its value at the last axis peak


def test_tibia_index_at_knee_and_ankle_by_hand():
    q = SOME_TURN
    leg = {"acceleration": np.zeros((N, 3)), "orientation": tile(q), "long_axis": [0, 0, 2.0]}
    f_knee, m_knee = np.zeros((N, 3)), np.zeros((N, 3))
    f_knee[12] = (10.0, 20.0, -7180.0)   # axial 7.18 kN compression along the tibia
    m_knee[12] = (90.0, 120.0, 55.0)     # bending |(90, 120)| = 150 N*m; 55 N*m torsion does not count
    f_ankle, m_ankle = np.zeros((N, 3)), np.zeros((N, 3))
    f_ankle[25] = (0.0, 0.0, 3590.0)
    m_ankle[25] = (0.0, -45.0, 0.0)
    segs = {"upper_leg_l": {"acceleration": np.zeros((N, 3))}, "lower_leg_l": leg,
            "foot_l": {"acceleration": np.zeros((N, 3))}}
    joints = {"knee_l": {"force_on_child": rotate(tile(q), f_knee), "moment_on_child": rotate(tile(q), m_knee)},
              # the ankle's load on the lower leg (its parent); the moment given on the foot's side only
              "ankle_l": {"force_on_parent": rotate(tile(q), f_ankle), "moment_on_child": -rotate(tile(q), m_ankle)}}
    r = score_arrays(T, segs, joints, extra=["crash"])
    assert TIBIA_CRITICAL == (225.0, 35900.0)
    assert r.measures["TI_UPPER_L"].peak == pytest.approx(150 / 225 + 7180 / 35900, rel=1e-12)
    assert r.measures["TI_LOWER_L"].peak == pytest.approx(45 / 225 + 3590 / 35900, rel=1e-12)
    assert r.measures["TI_UPPER_R"].reason == "no segment upper_leg_r in schema"


def test_not_available_with_a_reason_code():
    segs, joints = head_and_neck(SOME_TURN, {3: (1.0, 1.0, 1.0)})
    del joints["neck"]["moment_on_child"]
    r = score_arrays(T, segs, joints, extra=["crash"])
    assert r.measures["NIJ"].to_dict()["reason_code"] == "no-moment"
    assert r.measures["NIJ"].reason == "no moments for joint neck"
    assert r.measures["BRIC"].to_dict()["reason_code"] == "no-angular-velocity"
    del segs["head"]["orientation"]
    r = score_arrays(T, segs, joints, extra=["crash"])
    assert r.measures["BRIC"].reason == "no orientation for segment head"
    segs, joints = head_and_neck(SOME_TURN, {3: (1.0, 1.0, 1.0)})
    del segs["head"]["orientation"]
    joints["neck"]["axis_world"] = np.tile([0, 0, 1.0], (N, 1))  # enough for the paper's neck, not for Nij
    r = score_arrays(T, segs, joints, extra=["crash"])
    assert r.measures["D_NT"].available
    assert r.measures["NIJ"].reason == "no orientation for segment head (needed to rotate the neck axis)"


def canonical_log(tmp_path, name="crash.h5"):
    segs, joints = head_and_neck(SOME_TURN, {20: (1000.0, 3000.0, -40.0)},
                                 np.where(np.arange(N)[:, None] == 30, np.array(BRIC_CRITICAL) / 2, 0.0))
    bodies = {"head": segs["head"], "chest": segs["chest"]}
    return write_h5(tmp_path / name, {"time": T, "bodies": bodies, "joints": joints})


def test_cli_scores_nij_and_bric_from_the_canonical_layout(run, tmp_path):
    log = canonical_log(tmp_path)
    result, record = run.json("--schema", "canonical", "--crash", log)
    assert result.exit_code == 0, result.stderr
    assert round(record["measures"]["NIJ"]["peak"], 3) == 0.869
    assert round(record["measures"]["BRIC"]["peak"], 6) == 0.866025
    assert set(record["measures"]["NIJ"]) == set(record["measures"]["D_NT"]) - {"notes", "note_codes"} | {
        "notes", "note_codes"} & set(record["measures"]["NIJ"])
    assert record["measures"]["TI_UPPER_L"]["reason_code"] == "missing-segment"
    # the knees are in the canonical schema; a log without them is warned of only when they count
    assert not any("knee" in w for w in run.json("--schema", "canonical", log)[1]["warnings"])
    assert any("knee_l" in w for w in record["warnings"])


def schema_with(tmp_path, criteria: str, name: str = "overrides"):
    text = bundled_schemas()["canonical"].read_text().replace("name: canonical", f"name: {name}")
    path = tmp_path / f"{name}.yaml"
    path.write_text(text + f"criteria:\n{criteria}")
    return path


def test_crash_measures_are_overridden_in_a_schema(run, tmp_path):
    log = canonical_log(tmp_path)
    schema = schema_with(tmp_path, "  NIJ: {iarv: 0.5, filter: none}\n  HIC36: {window: 3 ms}\n"
                                   "  C3MS_CUM: {enabled: false}\n  BRIC: {iarv: 2}\n")
    result, record = run.json("--schema", schema, "--crash", log)
    assert result.exit_code == 0, result.stderr
    m = record["measures"]
    assert m["NIJ"]["iarv"] == 0.5 and m["NIJ"]["value"] == pytest.approx(m["NIJ"]["peak"] / 0.5)
    assert m["BRIC"]["value"] == pytest.approx(math.sqrt(3) / 4)
    assert m["HIC36"]["window_length"] == 0.003 and m["C3MS_CUM"]["reason_code"] == "disabled"
    _, plain = run.json("--schema", schema, log)  # without --crash the overrides are checked, not shown
    assert "NIJ" not in plain["measures"]
    bad = schema_with(tmp_path, "  NIJ: {iarv: -1}\n", "bad")
    assert run("--schema", bad, log).exit_code == 2
    listing = run("--criteria", "--crash", "--schema", schema).stdout
    assert "NIJ" in listing and "Eppinger" in listing and "Takhounts" in listing and "Mertz 1993" in listing
    nij_row = next(line.split() for line in listing.splitlines() if line.startswith("NIJ"))
    assert nij_row[1:6] == ["neck", "Nij", "-", "0.5", "600"]  # an instantaneous peak: no window


def test_csv_output_carries_the_crash_measures_only_when_asked(run, tmp_path):
    log = canonical_log(tmp_path)
    plain = list(csv.DictReader(io.StringIO(run("-f", "csv", "--schema", "canonical", log).stdout)))
    rows = list(csv.DictReader(io.StringIO(run("-f", "csv", "--schema", "canonical", "--crash", log).stdout)))
    crash_ids = [m.id for m in catalogue.of_sets(["crash"])]
    assert "NIJ" not in plain[0] and all(k in rows[0] for k in crash_ids)
    assert round(float(rows[0]["NIJ"]), 3) == 0.869 and rows[0]["TI_UPPER_L"] == ""
    assert {k: v for k, v in rows[0].items() if k not in crash_ids and k != "warnings"} == {
        k: v for k, v in plain[0].items() if k != "warnings"}


def test_nij_and_bric_risk_and_the_nij_band():
    segs, joints = head_and_neck(SOME_TURN, {20: (1000.0, 3000.0, -40.0)},
                                 np.where(np.arange(N)[:, None] == 30, np.array(BRIC_CRITICAL) / 2, 0.0))
    plain = score_arrays(T, segs, joints)
    add_assessments(plain, risk=True, rating="iihs")
    assert "neck_ais3_nij" not in plain.assessments["risk"]["curves"]  # only with the crash set
    assert "neck_nij" not in plain.assessments["rating"]["items"]
    r = score_arrays(T, segs, joints, extra=["crash"])
    add_assessments(r, risk=True, rating="iihs")
    nij, bric = r.measures["NIJ"].peak, math.sqrt(3) / 2
    curves = r.assessments["risk"]["curves"]
    assert curves["neck_ais3_nij"]["p"] == pytest.approx(1 / (1 + math.exp(3.2269 - 1.9688 * nij)), rel=1e-12)
    for n, s in zip(range(1, 6), (0.120, 0.602, 0.987, 1.204, 1.252)):
        assert curves[f"brain_ais{n}_bric"]["p"] == pytest.approx(1 - math.exp(-(bric / s) ** 2.84), rel=1e-12)
    # the neck counts once in the combination, with the larger of its curves
    over = r.assessments["risk"]["combined"]["over"]
    assert "neck_ais3_nij" in over and "neck_ais3_axial" not in over
    assert curves["neck_ais3_axial"]["p"] < curves["neck_ais3_nij"]["p"]
    assert r.assessments["rating"]["items"]["neck_nij"]["rating"] == "acceptable"  # 0.8 < 0.869 <= 1.0


def test_recorded_units_and_schema_units_of_moments(tmp_path, run):
    import h5py
    log = canonical_log(tmp_path)
    with h5py.File(log, "a") as f:
        f["joints/neck/moment_on_child"][...] = f["joints/neck/moment_on_child"][...] * 1e3  # now N*mm
    schema = tmp_path / "mm.yaml"
    text = bundled_schemas()["canonical"].read_text()
    schema.write_text(text.replace("moment: N*m", "moment: N*mm"))
    _, record = run.json("--schema", schema, "--crash", log)
    assert round(record["measures"]["NIJ"]["peak"], 3) == 0.869


def test_the_guard_on_an_instantaneous_peak():
    # an Nij held by one sample is flagged; one held for 2 ms (21 samples, with the samples
    # either side where it rises and falls 23) is not
    segs, joints = head_and_neck(SOME_TURN, {20: (1000.0, 3000.0, -40.0)})
    spike = score_arrays(T, segs, joints, extra=["crash"], guard=True)
    assert "peak-artefact" in spike.measures["NIJ"].to_dict()["note_codes"]
    assert any(w.startswith("NIJ: peak held up by 1 of its 3 samples") for w in spike.warnings)
    segs, joints = head_and_neck(SOME_TURN, {k: (1000.0, 3000.0, -40.0) for k in range(5, 26)})
    held = score_arrays(T, segs, joints, extra=["crash"], guard=True).measures["NIJ"]
    assert "peak-artefact" not in held.to_dict()["note_codes"]
    assert any(n.startswith("peak window holds 23 samples") for n in held.notes)


def test_csv_logs_carry_moments_and_angular_velocity_as_columns(run, tmp_path):
    from logmaker import write_csv
    segs, joints = head_and_neck(SOME_TURN, {20: (1000.0, 3000.0, -40.0)},
                                 np.where(np.arange(N)[:, None] == 30, np.array(BRIC_CRITICAL) / 2, 0.0))
    log = write_csv(tmp_path / "crash.csv", {"time": T, "bodies": segs, "joints": joints})
    assert "joints/neck/moment_on_child.x" in log.read_text().splitlines()[0]
    result, record = run.json("--schema", "canonical", "--crash", "--risk", "--rating", "iihs", log)
    assert result.exit_code == 0, result.stderr
    assert round(record["measures"]["NIJ"]["peak"], 3) == 0.869
    assert round(record["measures"]["BRIC"]["peak"], 6) == 0.866025
    nij = record["measures"]["NIJ"]["peak"]
    assert record["risk"]["curves"]["neck_ais3_nij"]["p"] == pytest.approx(1 / (1 + math.exp(3.2269 - 1.9688 * nij)))
    assert record["rating"]["items"]["neck_nij"] == {"rating": "acceptable", "value": nij, "measure": "NIJ",
                                                     "source": record["rating"]["items"]["neck_nij"]["source"]}


def test_moments_and_angular_velocity_are_filtered_with_the_measures_class():
    from injurycli.core.filters import cfc_filter
    rng = np.random.default_rng(11)
    n = 400
    t = np.arange(n) * 1e-4
    moment, omega = rng.normal(size=(n, 3)) * 50, rng.normal(size=(n, 3)) * 10
    force = rng.normal(size=(n, 3)) * 1000
    q = np.tile(SOME_TURN, (n, 1))
    segs = {"head": {"acceleration": np.zeros((n, 3)), "orientation": q, "angular_velocity": omega},
            "chest": {"acceleration": np.zeros((n, 3))}}
    joints = {"neck": {"force_on_child": force, "moment_on_child": moment}}
    raw = score_arrays(t, segs, joints, extra=["crash"])
    filtered = score_arrays(t, segs, joints, extra=["crash"], filter="j211")
    # the same measures on inputs filtered by hand with each one's class: Nij 600, BrIC 60
    by_hand_nij = score_arrays(t, segs, {"neck": {"force_on_child": cfc_filter(force, 1e-4, 600),
                                                  "moment_on_child": cfc_filter(moment, 1e-4, 600)}},
                               extra=["crash"]).measures["NIJ"].peak
    head = dict(segs["head"], angular_velocity=cfc_filter(omega, 1e-4, 60))
    by_hand_bric = score_arrays(t, {**segs, "head": head}, joints, extra=["crash"]).measures["BRIC"].peak
    assert filtered.measures["NIJ"].peak == pytest.approx(by_hand_nij, rel=1e-12)
    assert filtered.measures["BRIC"].peak == pytest.approx(by_hand_bric, rel=1e-12)
    assert filtered.measures["NIJ"].peak < raw.measures["NIJ"].peak
    assert "filtered" in filtered.measures["BRIC"].to_dict()["note_codes"]


def test_load_file_loads_moments_and_angular_velocity_only_for_the_sets_asked(tmp_path):
    from injurycli.api import load_file
    from injurycli.core.scoring import score_character
    log = canonical_log(tmp_path)
    _, plain, _ = load_file(log, schema="canonical")
    assert plain.character.joints["neck"].moment_on_child is None
    assert plain.character.segments["head"].angular_velocity is None
    _, data, _ = load_file(log, schema="canonical", extra=("crash",))
    r = score_character(data.character, extra=("crash",))
    assert round(r.measures["NIJ"].peak, 3) == 0.869 and round(r.measures["BRIC"].peak, 6) == 0.866025


def test_bric_reads_the_head_axes_from_the_neck_frame():
    # a head whose local Y is along the neck and local Z anterior (forward [0, 0, 1]):
    # anatomical x = local Z, z = local Y, y = z x x = local X
    q = SOME_TURN
    omega_local = np.zeros((N, 3))
    omega_local[10] = (0.0, 0.0, BRIC_CRITICAL[0])        # about the anterior axis, its full critical value
    segs = {"head": {"acceleration": np.zeros((N, 3)), "orientation": tile(q),
                     "angular_velocity": rotate(tile(q), omega_local)},
            "chest": {"acceleration": np.zeros((N, 3))}}
    neck = {"force_on_child": np.zeros((N, 3)), "forward": [0, 0, 1.0]}
    r = score_arrays(T, segs, {"neck": neck}, extra=["crash"])
    assert r.measures["BRIC"].peak == pytest.approx(1.0, rel=1e-12)
    # read about the head body's own axes (no neck) it would count against the z critical value
    alone = score_arrays(T, segs, extra=["crash"])
    assert alone.measures["BRIC"].peak == pytest.approx(BRIC_CRITICAL[0] / BRIC_CRITICAL[2], rel=1e-12)
