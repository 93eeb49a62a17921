"""One run in a worker (a real short run) and the Parquet store of a campaign folder."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from ftcnet.campaign.spec import load_campaign
from ftcnet.campaign.store import SCHEMA, CampaignStore, read_runs, stored_keys
from ftcnet.campaign.worker import run_one
from ftcnet.errors import InputError
from ftcnet.sim.engine import run
from ftcnet.sim.scenario import Scenario

from .conftest import write_spec


def _hash(res) -> str:  # type: ignore[no-untyped-def]
    h = hashlib.sha1()
    for name, col in res.traces.items():
        h.update(name.encode())
        h.update(np.ascontiguousarray(col).tobytes())
    for e in res.events:
        h.update(f"{e.t_s!r}{e.kind}{e.node}{e.fault_class}".encode())
    return h.hexdigest()


@pytest.fixture(scope="module")
def plan(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    return load_campaign(write_spec(tmp_path_factory.mktemp("spec"))).plan()


def test_a_planned_scenario_runs_the_same_trajectory_as_its_table(plan) -> None:  # type: ignore[no-untyped-def]
    # the worker re-validates the plan's dump: same scenario, same trajectory
    r = next(p for p in plan if p.case == "resistance")
    direct = Scenario.from_mapping(r.scenario)
    again = Scenario.from_mapping(Scenario.from_mapping(r.scenario).model_dump(mode="json"))
    assert _hash(run(direct)) == _hash(run(again))


def test_a_row_holds_the_runs_metrics(plan) -> None:  # type: ignore[no-untyped-def]
    r = next(p for p in plan if p.case == "resistance")
    row = run_one(r.payload())
    assert row["ok"] and row["error_class"] is None
    res = run(Scenario.from_mapping(r.scenario))
    y = res.lengths_mm()
    spread = y.max(axis=1) - y.min(axis=1)
    # J of (29) is the mean spread; the time above delta counts samples x period
    assert row["J_mm"] == pytest.approx(float(np.mean(spread)), rel=1e-12)
    delta = r.scenario["coordinator"]["delta_mm"]
    assert row["above_delta_s"] == pytest.approx(np.count_nonzero(spread > delta) * 0.01)
    (w,) = row["windows"]
    sel = (res.t_s >= 2.5) & (res.t_s < 4.0)
    assert w["J_mm"] == pytest.approx(float(np.mean(spread[sel])), rel=1e-12)
    (f,) = row["faults"]
    fs = r.scenario["faults"][0]
    assert (f["kind"], f["actuator"], f["onset_s"]) == ("resistance", fs["actuator"], fs["onset_s"])
    assert row["exposure_s"] == pytest.approx(fs["onset_s"])
    assert row["simulated_s"] == pytest.approx(4.0)
    # the bus statistics, a column each, as the engine's summary of the same run
    assert {k: row[f"bus_{k}"] for k in res.bus.to_dict()} == res.bus.to_dict()
    assert row["bus_frames"] > 0 and row["bus_dropped"] == 0
    assert 0.0 < row["bus_load_pct_mean"] <= row["bus_load_pct_max"] < 100.0


def test_every_bus_statistic_has_its_column() -> None:
    import dataclasses

    from ftcnet.campaign.store import SCHEMA
    from ftcnet.sim.result import BusSummary

    kinds = {"int": "int64", "float": "double", "dict[str, int] | None": "map<string, int64>"}
    for f in dataclasses.fields(BusSummary):
        assert str(SCHEMA.field(f"bus_{f.name}").type) == kinds[str(f.type)], f.name


def test_a_run_that_raises_is_a_row_with_its_error(plan) -> None:  # type: ignore[no-untyped-def]
    r = next(p for p in plan if p.case == "overlap")
    row = run_one(r.payload())
    assert row["ok"] is False
    assert row["error_class"] == "FaultError" and "overlaps" in row["error_message"]
    assert row["n_faults"] == 2 and row["key"] == r.key


def test_store_round_trip_keeps_one_row_per_key(tmp_path: Path, plan) -> None:  # type: ignore[no-untyped-def]
    rows = [run_one(p.payload()) for p in plan[:2]]
    store = CampaignStore(tmp_path / "c")
    store.open("small", "x", [p.key for p in plan], resume=False)
    store.write_batch(rows)
    store.write_batch(rows[:1])  # a batch written again (a resumed campaign's race)
    (store.runs / ".part-x.parquet.part").write_bytes(b"half")  # an interrupted write
    table = read_runs(tmp_path / "c")
    assert table.schema.equals(SCHEMA)
    assert table.num_rows == 2 and stored_keys(tmp_path / "c") == {r["key"] for r in rows}
    back = table.to_pylist()
    for a, b in zip(rows, back, strict=True):
        assert a["J_mm"] == b["J_mm"] and a["faults"] == b["faults"] and a["key"] == b["key"]
        assert a.get("bus_frames") == b["bus_frames"]  # None in an error row
    assert all(pq.read_table(p).num_rows >= 1 for p in store.runs.glob("part-*.parquet"))


def test_a_folder_of_results_is_not_overwritten(tmp_path: Path) -> None:
    store = CampaignStore(tmp_path / "c")
    store.open("small", "x", ["k"], resume=False)
    assert store.write_batch([]) is None
    # a campaign that stored no row yet (no cluster reached) leaves a reusable folder
    CampaignStore(tmp_path / "c").open("other", "x", ["k"], resume=False)
    store.open("small", "x", ["k"], resume=False)
    (tmp_path / "c" / "runs" / "part-0.parquet").write_bytes(b"")  # a stored batch
    with pytest.raises(InputError, match="use --resume"):
        CampaignStore(tmp_path / "c").open("small", "x", ["k"], resume=False)
    with pytest.raises(InputError, match="holds campaign 'small', not 'other'"):
        CampaignStore(tmp_path / "c").open("other", "x", ["k"], resume=True)
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="not a folder"):
        CampaignStore(tmp_path / "f").open("small", "x", ["k"], resume=False)


def test_resume_of_another_version_or_spec_text_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    from ftcnet.cli import main

    spec = write_spec(tmp_path)
    out = tmp_path / "c"
    store = CampaignStore(out)
    store.open("small", spec.read_text(), ["k"], resume=False)
    (out / "runs" / "part-0.parquet").write_bytes(b"")  # a stored batch
    # the same folder, resumed from an edited spec text: refused before anything runs
    edited = write_spec(tmp_path, spec.read_text() + "\n# edited\n", "edited.toml")
    assert main(["campaign", "run", str(edited), "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "another text of spec 'small'" in err
    # the folder written by another ftcnet version
    m = json.loads((out / "manifest.json").read_text())
    (out / "manifest.json").write_text(json.dumps({**m, "ftcnet_version": "0.0.1"}))
    assert main(["campaign", "run", str(spec), "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "written by ftcnet 0.0.1" in err
    (out / "manifest.json").write_text("{half")  # a corrupt manifest: exit 2 too
    assert main(["campaign", "run", str(spec), "--out", str(out), "--resume"]) == 2
    assert "not a campaign manifest" in capsys.readouterr().err


def test_the_report_reads_only_the_plans_keys(tmp_path: Path, plan) -> None:  # type: ignore[no-untyped-def]
    from ftcnet.campaign.report import build_report

    rows = [run_one(p.payload()) for p in plan[:2]]
    store = CampaignStore(tmp_path / "c")
    store.open("small", "x", [rows[0]["key"]], resume=False)  # a plan of the first run only
    store.write_batch(rows)  # the second row: a run of an older plan of this folder
    assert stored_keys(tmp_path / "c") == {r["key"] for r in rows}
    assert read_runs(tmp_path / "c", [rows[0]["key"]]).column("key").to_pylist() == [
        rows[0]["key"]]
    rep = build_report(tmp_path / "c")
    assert rep.runs["key"].tolist() == [rows[0]["key"]]


def test_isolation_time_is_that_of_the_scored_node() -> None:
    from ftcnet.campaign.worker import _isolated_s
    from ftcnet.coordinator.events import Event

    # two faults with one onset (10 s): node 2 isolated at 12 s, node 3 at 14 s
    events = [Event(12.0, "isolation", 2), Event(14.0, "isolation", 3)]
    score = {"isolated_by": "coordinator", "onset_s": 10.0, "isolated_node": 3}
    assert _isolated_s(events, score, float("inf")) == 14.0
    assert _isolated_s(events, {**score, "isolated_node": 2}, float("inf")) == 12.0
