"""``python -m swarmzoo.integrations.bench``: every stack steps worlds with the ground station,
with and without comm vectors."""

from __future__ import annotations

import json

import pytest
from swarmzoo.integrations.bench import main

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::DeprecationWarning")

CASES = ["pettingzoo_parallel", "pettingzoo_aec", "supersuit_vec_4_worlds"]


@pytest.mark.parametrize("comm_dim", [0, 8])
def test_bench_cases_step_the_station_and_comm(tmp_path, capsys, comm_dim):
    out = tmp_path / "bench.json"
    cases = [*CASES, "torchrl_pettingzoo_wrapper", "torchrl_native_64_worlds"]
    argv = ["--steps", "20", "--max-steps", "8", "--json", str(out), "--cases", *cases]
    assert main([*argv, "--comm-dim", str(comm_dim)]) == 0
    doc = json.loads(out.read_text())
    assert doc["comm_dim"] == comm_dim and sorted(doc["env_steps_per_s"]) == sorted(cases)
    assert all(v > 0 for v in doc["env_steps_per_s"].values())
    assert capsys.readouterr().out.count("env-steps/s") == len(cases)


def test_bench_refuses_bad_arguments():
    with pytest.raises(SystemExit):
        main(["--steps", "5"])
    with pytest.raises(SystemExit):
        main(["--comm-dim", "-1"])
