"""furuta bench: the quick run measures everything and writes valid JSON; bad arguments exit 2.

A smoke test, not a timed test: the figures themselves are not checked.
"""

import json

import pytest

from experiments.cli import main


def test_quick_bench_prints_the_targets_and_writes_json(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--quiet", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "targets" in printed and "CartPole-v1" in printed and "bare RK4" in printed

    data = json.loads(out.read_text(encoding="utf-8"))
    assert {"config", "provenance", "elapsed_s", "results", "targets"} <= set(data)
    assert data["config"]["quick"] is True and data["provenance"]["versions"]["numba"]
    results = data["results"]
    assert set(results) == {"single", "vector", "sb3", "lmi", "startup"}
    assert set(results["single"]) == {
        "FurutaHold-v0",
        "FurutaHold-v0 noisy",
        "FurutaNav-v0",
        "CartPole-v1",
    }
    assert all(r["per_s"] > 0 and r["cpu_per_s"] > 0 for r in results["single"].values())
    sizes = [at["num_envs"] for at in results["vector"]]
    assert 1024 in sizes
    for at in results["vector"]:
        assert {(r["env_id"], r["policy"]) for r in at["envs"]} == {
            (env_id, policy)
            for env_id in ("FurutaHold-v0", "FurutaNav-v0")
            for policy in ("hinf", "zero")
        }
        assert at["kernel"]["per_s"] > 0 and at["bare_rk4"]["per_s"] > 0
    sb3 = results["sb3"]
    assert set(sb3["env_step"]) == {"dummy", "native", "native_info"}
    ppo = sb3["ppo"][0]
    assert ppo["num_envs"] == 16
    for kind in ("dummy", "native"):
        assert ppo[kind]["collect"]["per_s"] > 0 and ppo[kind]["train"]["per_s"] > 0
        assert set(ppo[kind]["per_step_us"]) == {"policy", "env_step", "vec_normalize"}
    assert results["lmi"]["gamma"] > 0
    cold = results["startup"]["cold_start"]
    assert cold["best_s"] > 0 and cold["phases"]["torch_imported"] is False
    names = [t["target"] for t in data["targets"]]
    assert len(names) == 5  # no bench-duration verdict for a quick run
    assert all(t["passed"] in (True, False) for t in data["targets"])


@pytest.mark.parametrize(
    "argv",
    [
        ["bench", "--repeat", "0"],
        ["bench", "--torch-threads", "0"],
        ["bench", "--only", "nothing"],
        ["bench", "--repeat", "two"],
    ],
)
def test_bad_arguments_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "error" in capsys.readouterr().err


def test_soak_counts_non_finite_steps_and_memory(tmp_path, capsys):
    out = tmp_path / "soak.json"
    assert main(["bench", "--soak", "2e3", "--soak-envs", "64", "-q", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "2,048 steps of FurutaNav-v0 (64 envs)" in printed and "growth" in printed
    result = json.loads(out.read_text())["soak"]
    assert result["steps"] == 2048 and result["nonfinite_obs"] == 0
    assert result["nonfinite_rewards"] == 0 and result["episodes"] >= 0
    with pytest.raises(SystemExit) as code:
        main(["bench", "--soak", "1.5"])
    assert code.value.code == 2


def test_the_ablation_scores_variants_beside_hinf_and_lqr(tmp_path, capsys):
    from agents.pretrained import shipped
    from experiments.studies.ablation import main as ablation

    seed0 = shipped()["ppo-residual-lqr"][0]
    md = tmp_path / "ablation.md"
    argv = [f"residual-lqr={seed0}", "--out", str(tmp_path / "e"), "--episodes", "1"]
    argv += ["--md", str(md)]
    assert ablation(argv) == 0
    lines = md.read_text().strip().splitlines()
    assert lines[0].startswith("| agent | what changes | hold: falls |")
    assert [line.split(" | ")[0] for line in lines[2:]] == ["| residual-lqr", "| hinf", "| lqr"]
    assert "the recipe as a residual on LQR" in lines[2]
    assert lines[-1] in capsys.readouterr().out  # printed too


def test_the_ablation_wants_label_equals_run(tmp_path):
    from experiments.studies.ablation import main as ablation

    with pytest.raises(SystemExit) as exc:
        ablation(["full", "--out", str(tmp_path / "e")])
    assert exc.value.code == 2
