"""The versioned HDF5 dataset format: round trip, folds and clear failures."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from conftest import make_demo_record

from asm_envs.datasets.hdf5 import (
    FORMAT_VERSION,
    DatasetError,
    DemoRecord,
    PrimitivePairs,
    assemble_dataset,
    demo_id_for,
    load_dataset,
    read_demos,
    write_dataset,
    write_demo_file,
)

SETTINGS = (2.5, 5.0, 7.5)
K = 4


def make_demos(seed: int = 0) -> list[DemoRecord]:
    rng = np.random.default_rng(seed)
    return [make_demo_record(rng, SETTINGS[si], si, k)
            for si in range(len(SETTINGS)) for k in range(K)]


META = {"settings_deg": list(SETTINGS), "seed": 0, "skill_digest": "abc"}


def assert_same(a: DemoRecord, b: DemoRecord) -> None:
    assert (a.demo_id, a.roll_deg, a.trial, a.setting_index, a.seed) == (
        b.demo_id, b.roll_deg, b.trial, b.setting_index, b.seed)
    for key in a.raw:
        np.testing.assert_array_equal(a.raw[key], b.raw[key])
        assert a.raw[key].dtype == b.raw[key].dtype
    for i in (1, 2, 3):
        for name in ("t", "p", "u", "dS", "C_target"):
            np.testing.assert_array_equal(getattr(a.primitives[i], name),
                                          getattr(b.primitives[i], name))


def test_round_trip_is_exact(tmp_path):
    demos = make_demos()
    path = tmp_path / "d.h5"
    write_dataset(path, demos, META)
    ds = load_dataset(path)
    assert ds.metadata == META
    assert ds.demo_ids == [d.demo_id for d in demos]
    for a, b in zip(demos, ds.demos, strict=True):
        assert_same(a, b)
    stacked = ds.primitive(2)
    assert stacked.dS.shape == (sum(len(d.primitives[2].t) for d in demos), 38)
    np.testing.assert_array_equal(stacked.C[stacked.demo == 3], demos[3].primitives[2].C_target)


def test_parts_assemble_to_the_same_dataset(tmp_path):
    demos = make_demos(1)
    parts = []
    for d in demos:
        parts.append(tmp_path / f"{d.demo_id}.h5")
        write_demo_file(parts[-1], d, META)
    assemble_dataset(tmp_path / "all.h5", parts, META)
    for a, b in zip(demos, read_demos(tmp_path / "all.h5"), strict=True):
        assert_same(a, b)
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temp files


def test_leave_one_demo_out_folds_never_leak(tmp_path):
    write_dataset(tmp_path / "d.h5", make_demos(), META)
    ds = load_dataset(tmp_path / "d.h5")
    assert ds.n_folds == K
    seen = []
    for k in range(K):
        train, held = ds.leave_one_demo_out(k)
        assert set(train).isdisjoint(held)
        assert sorted([*train, *held]) == list(range(len(ds)))
        # One held-out demo per setting, all with trial k.
        assert sorted(ds.demos[j].roll_deg for j in held) == sorted(SETTINGS)
        assert {ds.demos[j].trial for j in held} == {k}
        assert k not in {ds.demos[j].trial for j in train}
        rows = ds.primitive(3)
        assert not np.isin(rows.demo[np.isin(rows.demo, train)], held).any()
        seen.extend(held.tolist())
    assert sorted(seen) == list(range(len(ds)))
    with pytest.raises(ValueError, match="k="):
        ds.leave_one_demo_out(K)


def test_nominal_demos_without_pairs_round_trip(tmp_path):
    demo = make_demos()[0]
    nominal = DemoRecord(demo.demo_id, 0.0, 0, 0, demo.seed, demo.raw, {})
    write_dataset(tmp_path / "n.h5", [nominal], META)
    ds = load_dataset(tmp_path / "n.h5")
    assert ds.demos[0].primitives == {}
    np.testing.assert_array_equal(ds.demos[0].raw["segments"], demo.raw["segments"])
    with pytest.raises(DatasetError, match="nominal"):
        ds.primitive(2)


def test_wrong_version_is_rejected_by_name(tmp_path):
    path = tmp_path / "d.h5"
    write_dataset(path, make_demos()[:2], META)
    with h5py.File(path, "a") as f:
        f.attrs["format_version"] = FORMAT_VERSION + 1
    with pytest.raises(DatasetError, match=r"d\.h5.*format_version"):
        load_dataset(path)


def test_truncated_file_is_rejected_by_name(tmp_path):
    path = tmp_path / "d.h5"
    write_dataset(path, make_demos(), META)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match=r"d\.h5"):
        load_dataset(path)


def test_missing_group_is_rejected_by_name(tmp_path):
    path = tmp_path / "d.h5"
    write_dataset(path, make_demos()[:2], META)
    with h5py.File(path, "a") as f:
        del f["demos"][demo_id_for(0, 1)]["prim2"]
    with pytest.raises(DatasetError, match=r"s0_t01.*prim2"):
        load_dataset(path)


def test_missing_file_and_foreign_file(tmp_path):
    with pytest.raises(DatasetError, match="no such"):
        load_dataset(tmp_path / "nope.h5")
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f.attrs["kind"] = "something else"
    with pytest.raises(DatasetError, match="kind"):
        load_dataset(tmp_path / "other.h5")


def test_bad_pairs_are_rejected():
    # dS takes the sensor's channel count (38 with the BioTacs), but one row per pair and
    # at least one channel
    for ds in (np.zeros((2, 38)), np.zeros((3, 0)), np.zeros(3)):
        with pytest.raises(ValueError, match="dS"):
            PrimitivePairs(t=np.zeros(3), p=np.zeros(3), u=np.zeros(3), dS=ds,
                           C_target=np.zeros((3, 3)))
    PrimitivePairs(t=np.zeros(3), p=np.zeros(3), u=np.zeros(3), dS=np.zeros((3, 4)),
                   C_target=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="C_target"):
        PrimitivePairs(t=np.zeros(2), p=np.zeros(2), u=np.zeros(2), dS=np.zeros((2, 38)),
                       C_target=np.full((2, 3), np.nan))
