"""The same study through a real Dask LocalCluster gives the same table as the local executor."""
from __future__ import annotations

import pytest

from rheoflow.study import load_study, run_study
from rheoflow.study import summary

distributed = pytest.importorskip("distributed")  # in the test extra: present whenever the suite is installed

STUDY = {"base": {"solver": {"cells": 40}, "geometry": {"depth": 0.005}},
         "sweep": {"product": {"rheology.model": ["mu_i", "newtonian"], "geometry.theta_deg": [22, 24, 40]}},
         "models": {"newtonian": {"rheology": {"viscosity": 0.5}}}}
TIMING = {"wall_time_s"}


def test_dask_local_cluster_matches_local_processes(tmp_path):
    study = load_study(STUDY)
    local = run_study(study, tmp_path / "local", scheduler=None, workers=2, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        dask = run_study(study, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    a, b = summary.read(local / "summary.csv"), summary.read(dask / "summary.csv")
    assert [r["case"] for r in a] == [r["case"] for r in b] == [c.name for c in study.cases]
    assert set(a[0]) == set(b[0])
    for ra, rb in zip(a, b):
        for key in set(ra) - TIMING:
            assert ra[key] == rb[key], (ra["case"], key)
    assert sum(r["status"] == "ok" for r in b) == 5  # mu_i at 40 deg has no steady flow, in both
