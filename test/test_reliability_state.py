"""The belief state file and exactly-once application, without ROS (docs/reliability.md)."""

from __future__ import annotations

import copy
import os
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from search_planner.io import belief_file
from search_planner.io.belief_file import StateFileError, back_up, read_state, write_state
from search_planner.model.belief import BeliefState, DetectionError
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.detection_window import DUPLICATE, NEW, STALE, DetectionWindow, identity
from search_planner.model.fingerprint import model_fingerprint
from search_planner.model.scenario import load_scenario, parse_scenario, scenario_text

SMALL = load_scenario("small")
DOC = yaml.safe_load(scenario_text("small"))


def variant(change) -> object:
    doc = copy.deepcopy(DOC)
    change(doc)
    return parse_scenario(doc)


def filled_state(scenario=SMALL, window: int = 100) -> BeliefState:
    state = BeliefState(scenario, window=window)
    x, y = scenario.cell_centre(1, 2)
    for i, (kind, value) in enumerate([("search", 1), ("search", 0), ("environment", 1), ("search", 2)]):
        state.receive(kind, 1_000 + i, scenario.frame_id, x, y, value)
    with pytest.raises(DetectionError):
        state.receive("search", 5, "odom", x, y, 1)
    return state


# ----------------------------------------------------------------------------- fingerprint


def test_fingerprint_follows_the_model_not_the_file():
    same = [variant(lambda d: d.update(name="renamed")),
            variant(lambda d: d["missions"]["search"].update(budget=99)),
            parse_scenario(yaml.safe_load(yaml.safe_dump(DOC, default_flow_style=True)))]
    assert {model_fingerprint(s) for s in same} == {model_fingerprint(SMALL)}
    other = [variant(lambda d: d["objects"].update(prior=[0.5, 0.5])),           # same shapes, other prior
             variant(lambda d: d["environments"][0].update(detection=0.61)),    # other sensor
             variant(lambda d: d["regions"].update(M=[0.8, 0.2])),              # other environment prior
             variant(lambda d: d["grid"].update(resolution=2.0)),               # other geometry
             variant(lambda d: d["layout"].__setitem__(0, "S M U S"))]          # other layout, same shape
    prints = [model_fingerprint(s) for s in other]
    assert model_fingerprint(SMALL) not in prints and len(set(prints)) == len(prints)


# ----------------------------------------------------------------------------- round trip


def test_state_file_round_trip_restores_everything(tmp_path):
    state = filled_state()
    path = tmp_path / "belief.npz"
    state.save(path)
    restored = BeliefState(SMALL, window=100)
    restored.load(path)
    for name in ("log_lik_z", "log_lik_y"):
        np.testing.assert_array_equal(getattr(restored.evidence, name), getattr(state.evidence, name))
    assert restored.counters == state.counters and state.counters.as_dict() == {
        "applied": 4, "dropped": 1, "duplicates": 0, "stale": 0}
    # the identities survive: resending the same four is four duplicates, nothing applied
    x, y = SMALL.cell_centre(1, 2)
    before = restored.objects()
    verdicts = [restored.receive(kind, 1_000 + i, "map", x, y, v)
                for i, (kind, v) in enumerate([("search", 1), ("search", 0), ("environment", 1), ("search", 2)])]
    assert verdicts == [DUPLICATE] * 4 and restored.counters.duplicates == 4 and restored.counters.applied == 4
    np.testing.assert_array_equal(restored.objects(), before)


def test_every_evidence_array_is_saved_generically(tmp_path, monkeypatch):
    """A CellEvidence with one more array (e.g. visit counters) is saved and restored whole."""
    from dataclasses import dataclass, field

    @dataclass
    class WithVisits(CellEvidence):
        visits: np.ndarray = field(default_factory=lambda: np.zeros(SMALL.n_cells, dtype=np.int64))

        @classmethod
        def empty(cls, scenario):
            base = CellEvidence.empty(scenario)
            return cls(base.log_lik_z, base.log_lik_y, visits=np.zeros(scenario.n_cells, dtype=np.int64))

    monkeypatch.setattr("search_planner.model.belief.CellEvidence", WithVisits)
    state = BeliefState(SMALL)
    state.evidence.visits[3] = 7
    state.save(tmp_path / "s.npz")
    restored = BeliefState(SMALL)
    restored.load(tmp_path / "s.npz")
    assert restored.evidence.visits.tolist() == [0, 0, 0, 7] + [0] * 8


# ----------------------------------------------------------------------------- refusals


def refused(path, scenario=SMALL) -> str:
    before = path.read_bytes()
    state = BeliefState(scenario)
    with pytest.raises(StateFileError) as err:
        state.load(path)
    assert path.read_bytes() == before  # never touched
    assert str(path) in str(err.value)
    assert state.counters.applied == 0 and not state.evidence.log_lik_z.any()  # state unchanged
    return str(err.value)


def write_earlier_release_file(path, scenario=SMALL) -> None:
    """A state file as the belief server of an earlier release (commit 4bc3659, BeliefState.save)
    wrote it: no header, the evidence, two counters and the grid's shape."""
    s = scenario
    with open(path, "wb") as f:
        np.savez(f, log_lik_z=np.zeros((s.n_cells, s.n_env, s.max_count + 1)), log_lik_y=np.zeros((s.n_cells, s.n_env)),
                 applied=3, dropped=1, shape=np.array([s.rows, s.cols, s.n_env, s.max_count + 1]))


@pytest.mark.parametrize("cut", [0, 1, 100, -1, -200])
def test_truncated_file_is_refused(tmp_path, cut):
    path = tmp_path / "s.npz"
    filled_state().save(path)
    data = path.read_bytes()
    path.write_bytes(data[:cut] if cut >= 0 else data[:len(data) + cut])
    assert "unreadable or truncated" in refused(path) or "checksum" in refused(path)


def test_garbage_and_corrupt_files_are_refused(tmp_path):
    path = tmp_path / "s.npz"
    path.write_bytes(os.urandom(3000))
    assert "unreadable" in refused(path)
    filled_state().save(path)
    # flip one byte of the stored log-likelihoods inside the (uncompressed) archive
    with zipfile.ZipFile(path) as z:
        info = z.getinfo("evidence.log_lik_z.npy")
    data = bytearray(path.read_bytes())
    data[info.header_offset + 30 + len(info.filename) + 200] ^= 0x01
    path.write_bytes(bytes(data))
    reason = refused(path)
    assert "checksum mismatch" in reason or "unreadable" in reason


def test_a_body_entry_rewritten_under_the_old_header_fails_the_checksum(tmp_path):
    """A well-formed archive (the zip CRCs are right) whose body no longer matches its header."""
    path = tmp_path / "s.npz"
    filled_state().save(path)
    with np.load(path) as data:
        contents = {name: data[name] for name in data.files}
    assert int(contents["counter.applied"]) == 4
    contents["counter.applied"] = np.array(5, dtype=np.int64)  # format, version, fingerprint, checksum kept
    np.savez(path, **contents)
    assert "checksum mismatch: the file is corrupt" in refused(path)


def test_another_scenarios_file_is_refused(tmp_path):
    other = variant(lambda d: d["objects"].update(prior=[0.5, 0.5]))  # same grid, same shapes
    path = tmp_path / "s.npz"
    filled_state(other).save(path)
    assert "another scenario model" in refused(path)


def test_other_versions_and_formats_are_refused(tmp_path, monkeypatch):
    path = tmp_path / "s.npz"
    write_earlier_release_file(path)
    assert "format version 1 (the unversioned file of an earlier release)" in refused(path)
    np.savez(path, log_lik_z=np.zeros((12, 2, 2)), shape=np.array([3, 4, 2, 2]))  # some other archive
    assert "not a belief state file (format missing)" in refused(path)
    np.savez(path, format=np.array(belief_file.FORMAT), log_lik_z=np.zeros((12, 2, 2)))
    assert "version 1" in refused(path)
    monkeypatch.setattr(belief_file, "VERSION", 3)
    filled_state().save(path)
    monkeypatch.setattr(belief_file, "VERSION", 2)
    assert "format version 3" in refused(path)
    for bad in (np.array("abc"), np.array([2, 2]), np.array(2.7)):  # a version that is not one integer
        np.savez(path, format=np.array(belief_file.FORMAT), version=bad, fingerprint=np.array("f"),
                 checksum=np.array("c"))
        assert "not a belief state file (version" in refused(path)


def test_only_this_files_cut_short_writes_are_leftovers(tmp_path):
    """The temporary files a crashed write of s[1].npz leaves (mkstemp's 8 characters) are found;
    those of s1.npz, of s[1].npz.x, a directory of that shape and another suffix are not."""
    ours = tmp_path / ".s[1].npz.ab_d12z9.tmp"
    others = [tmp_path / ".s1.npz.ab_d12z9.tmp", tmp_path / ".s[1].npz.x.ab_d12z9.tmp",
              tmp_path / ".s[1].npz.ab_d12z9.tmpx", tmp_path / ".s[1].npz.abc.tmp"]
    for f in (ours, *others):
        f.write_bytes(b"")
    (tmp_path / ".s[1].npz.zzzzzzzz.tmp").mkdir()
    assert belief_file.leftover_writes(tmp_path / "s[1].npz") == [ours]


def test_a_state_of_the_wrong_shape_is_refused(tmp_path):
    path = tmp_path / "s.npz"
    state = filled_state()
    arrays = state.to_arrays()
    arrays["evidence.log_lik_y"] = np.zeros((11, 2))
    write_state(path, state.fingerprint, arrays)
    assert "inconsistent contents" in refused(path)


# ----------------------------------------------------------------------------- atomic writes


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "s.npz"
    write_state(path, "f", {"a": np.arange(3)})
    old = path.read_bytes()

    def fail(*_args):
        raise OSError("disk full")

    monkeypatch.setattr(belief_file.os, "replace", fail)
    with pytest.raises(OSError):
        write_state(path, "f", {"a": np.arange(4)})
    assert path.read_bytes() == old and sorted(p.name for p in tmp_path.iterdir()) == ["s.npz"]


def test_a_write_fsyncs_file_and_directory_before_and_after_the_rename(tmp_path, monkeypatch):
    events = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(belief_file.os, "fsync", lambda fd: (events.append(("fsync", os.path.isdir(
        f"/proc/self/fd/{fd}"))), real_fsync(fd)))
    monkeypatch.setattr(belief_file.os, "replace", lambda a, b: (events.append(("rename", None)), real_replace(a, b)))
    write_state(tmp_path / "s.npz", "f", {"a": np.arange(3)})
    assert events == [("fsync", False), ("rename", None), ("fsync", True)]
    assert read_state(tmp_path / "s.npz", "f")["a"].tolist() == [0, 1, 2]


def test_backup_keeps_every_old_file(tmp_path):
    path = tmp_path / "s.npz"
    assert back_up(path) is None
    path.write_bytes(b"one")
    first = back_up(path)
    path.write_bytes(b"two")
    second = back_up(path)
    assert not path.exists() and first != second
    assert (first.read_bytes(), second.read_bytes()) == (b"one", b"two")


def unlockable_state_file(tmp_path: Path, where: str) -> Path:
    """A state-file path whose lock cannot be created: under a plain file (``plain.npz``, holding
    b"not a directory"), or in /proc (no new files there, even as root)."""
    if where == "parent is a file":
        (tmp_path / "plain.npz").write_bytes(b"not a directory")
        return tmp_path / "plain.npz" / "belief.npz"
    return Path("/proc") / f"search_planner_{os.getpid()}.npz"


@pytest.mark.parametrize("where", ["parent is a file", "procfs"])
def test_a_lock_that_cannot_be_created_is_a_state_file_error(tmp_path, where):
    path = unlockable_state_file(tmp_path, where)
    with pytest.raises(StateFileError) as err:
        belief_file.StateLock(path)
    assert f"state file {path}: cannot create its lock {path}.lock" in str(err.value)


def test_one_process_per_state_file(tmp_path):
    lock = belief_file.StateLock(tmp_path / "s.npz")
    with pytest.raises(StateFileError, match="in use"):
        belief_file.StateLock(tmp_path / "s.npz")
    lock.release()
    belief_file.StateLock(tmp_path / "s.npz").release()


# ----------------------------------------------------------------------------- identity window


class ReferenceWindow:
    """Brute force: remember everything recorded; the window is the `capacity` largest (stamp, key)
    recorded so far, the horizon the largest stamp recorded but outside it."""

    def __init__(self, capacity):
        self.capacity, self.recorded = capacity, {}

    def classify(self, topic, stamp, key):
        rec = sorted(self.recorded.get(topic, []))
        kept, evicted = rec[len(rec) - self.capacity:] if len(rec) > self.capacity else rec, \
            rec[:max(0, len(rec) - self.capacity)]
        if key in {k for _, k in kept}:
            return DUPLICATE
        return STALE if evicted and stamp <= max(s for s, _ in evicted) else NEW

    def record(self, topic, stamp, key):
        self.recorded.setdefault(topic, []).append((stamp, key))


def test_window_matches_brute_force_and_survives_arrays():
    rng = np.random.default_rng(7)
    window, reference = DetectionWindow(capacity=5), ReferenceWindow(5)
    for step in range(600):
        topic = ("search", "environment")[rng.integers(2)]
        stamp = int(rng.integers(0, 40))  # many repeats, out of order
        key = int(rng.integers(0, 60))
        verdict = window.classify(topic, stamp, key)
        assert verdict == reference.classify(topic, stamp, key), step
        if verdict == NEW:
            window.record(topic, stamp, key)
            reference.record(topic, stamp, key)
        if step % 97 == 0:
            window = DetectionWindow.from_arrays(window.to_arrays())
    assert len(window) == 10


def test_increasing_stamps_are_never_counted_twice_whatever_the_capacity():
    """The crash case: everything resent, stamps increasing, far more than the window holds."""
    state = BeliefState(SMALL, window=3)
    stream = [(int(i), *SMALL.cell_centre(i % 3, i % 4), float(i % 2)) for i in range(50)]
    for stamp, x, y, z in stream[:30]:
        assert state.receive("search", stamp, "map", x, y, z) == NEW
    verdicts = [state.receive("search", stamp, "map", x, y, z) for stamp, x, y, z in stream]
    assert verdicts == [STALE] * 27 + [DUPLICATE] * 3 + [NEW] * 20
    assert (state.counters.applied, state.counters.duplicates, state.counters.stale) == (50, 30, 27)
    once = CellEvidence.empty(SMALL)
    once.add_search(SMALL, np.array([(i % 3) * 4 + i % 4 for i in range(50)]), np.array([i % 2 for i in range(50)]))
    np.testing.assert_allclose(state.evidence.log_lik_z, once.log_lik_z, rtol=0, atol=1e-12)


def test_identity_is_every_field_and_stable():
    base = ("search", 5, "map", 1.0, 2.0, 3.0)
    keys = {identity(*base), identity("environment", *base[1:]), identity("search", 6, *base[2:]),
            identity("search", 5, "odom", 1.0, 2.0, 3.0), identity("search", 5, "map", 1.5, 2.0, 3.0),
            identity("search", 5, "map", 1.0, 2.5, 3.0), identity("search", 5, "map", 1.0, 2.0, 4.0)}
    assert len(keys) == 7
    assert identity("search", 5, "map", -0.0, 2.0, 3.0) == identity("search", 5, "map", 0.0, 2.0, 3.0)
    # blake2b-64 of the packed fields: the same in every process (no hash randomisation)
    import hashlib
    import struct
    h = hashlib.blake2b(struct.pack("<qddd", 5, 1.0, 2.0, 3.0), digest_size=8)
    h.update(b"search\0map")
    assert identity(*base) == int.from_bytes(h.digest(), "little", signed=True)


def test_huge_and_far_away_values_are_dropped_not_crashing():
    state = BeliefState(SMALL)
    for x, y, z in [(1e308, 1.0, 1.0), (1.0, -1e308, 1.0), (1.0, 1.0, 1e300), (1.0, 1.0, 2.0**60)]:
        with pytest.raises(DetectionError):
            state.receive("search", 1, "map", x, y, z)
    assert state.counters.dropped == 4 and state.counters.applied == 0


def test_an_invalid_detection_is_dropped_whatever_its_stamp():
    """Validation comes before the window: an invalid value older than the horizon is a drop, not stale."""
    state = BeliefState(SMALL, window=1)
    x, y = SMALL.cell_centre(1, 2)
    assert [state.receive("search", stamp, "map", x, y, 1) for stamp in (10, 20)] == [NEW, NEW]  # horizon 10
    for bad in (-3, 0.5, 2.0**60):
        with pytest.raises(DetectionError):
            state.receive("search", 5, "map", x, y, bad)
    with pytest.raises(DetectionError, match="frame"):
        state.receive("search", 5, "odom", x, y, 1)
    assert state.receive("search", 5, "map", x, y, 1) == STALE  # valid and older than the horizon
    assert state.counters.as_dict() == {"applied": 2, "dropped": 4, "duplicates": 1, "stale": 1}


def test_reset_forgets_identities():
    state = filled_state()
    state.reset()
    assert len(state.window) == 0 and state.counters.applied == 0
    x, y = SMALL.cell_centre(1, 2)
    assert state.receive("search", 1_000, "map", x, y, 1) == NEW


def test_background_writer_coalesces_and_ends_with_the_last_snapshot(tmp_path, monkeypatch):
    real, calls = belief_file.write_state, []

    def slow_write(path, fingerprint, arrays):
        calls.append(int(arrays["n"]))
        time.sleep(0.02)
        real(path, fingerprint, arrays)

    monkeypatch.setattr(belief_file, "write_state", slow_write)
    writer = belief_file.BackgroundWriter(tmp_path / "s.npz", "f", lambda exc: None)
    for n in range(50):
        writer.submit({"n": np.array(n)})
    writer.close()
    assert int(read_state(tmp_path / "s.npz", "f")["n"]) == 49  # the newest snapshot is on disk
    assert calls[-1] == 49 and len(calls) < 50 and calls == sorted(calls)  # coalesced, in order


def test_background_writer_reports_a_failed_write_and_goes_on(tmp_path, monkeypatch):
    real, errors = belief_file.write_state, []

    def failing_first(path, fingerprint, arrays):
        if int(arrays["n"]) == 0:
            raise OSError("disk full")
        real(path, fingerprint, arrays)

    monkeypatch.setattr(belief_file, "write_state", failing_first)
    writer = belief_file.BackgroundWriter(tmp_path / "s.npz", "f", errors.append)
    writer.submit({"n": np.array(0)})
    assert writer.flush() and [str(e) for e in errors] == ["disk full"] and not (tmp_path / "s.npz").exists()
    writer.submit({"n": np.array(1)})
    writer.close()
    assert int(read_state(tmp_path / "s.npz", "f")["n"]) == 1
