"""python -m experiments.studies.seed_curves: per-seed curves, the seed spread, curve files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from experiments.studies.seed_curves import load_curves, main


def _run(root: Path, seed: int, tracking: list[float]) -> Path:
    run = root / f"seed{seed}"
    run.mkdir(parents=True)
    evals = [
        {"timesteps": 1000 * (k + 1), "rms_tracking": v, "navigated": 1.0, "return": 10.0 * k}
        for k, v in enumerate(tracking)
    ]
    (run / "evaluations.json").write_text(json.dumps(evals), encoding="utf-8")
    meta = {
        "seed": seed,
        "timesteps_done": 1000 * len(tracking),
        "wall_time_s": 1.5,
        "command": f"furuta train --algo ppo --seed {seed}",
        "provenance": {"git_commit": "abc"},
    }
    (run / "metadata.json").write_text(json.dumps(meta), encoding="utf-8")
    return run


def test_table_gives_each_recipe_s_spread_at_the_last_evaluation(tmp_path, capsys) -> None:
    runs = [_run(tmp_path, s, [20.0, v]) for s, v in ((2, 16.0), (0, 15.0), (1, 19.0))]
    md, fig, bundle = tmp_path / "t.md", tmp_path / "f.png", tmp_path / "curves"
    spec = ",".join(str(r) for r in runs)
    argv = [f"r A={spec}", "--out", str(fig), "--md", str(md), "--bundle", str(bundle)]
    assert main(argv) == 0
    table = capsys.readouterr().out
    row = next(line for line in table.splitlines() if line.startswith("| r A |"))
    assert "| 3 | 2,000 |" in row and "15 / 16 / 19" in row  # min / median / max of tracking
    assert md.read_text(encoding="utf-8").strip() == table.strip()
    assert fig.stat().st_size > 1000
    # the curve files: sorted by seed, no run directory recorded, and the same table again
    files = sorted((bundle / "r-A").glob("*.json"))
    assert [f.name for f in files] == ["seed0.json", "seed1.json", "seed2.json"]
    assert str(tmp_path) not in files[0].read_text(encoding="utf-8")
    assert [c["seed"] for c in load_curves(spec)] == [0, 1, 2]
    assert main([f"r A={bundle / 'r-A'}", "--out", str(fig)]) == 0
    assert capsys.readouterr().out.strip() == table.strip()


@pytest.mark.parametrize(
    "argv",
    [["nolabel", "--out", "x.png"], ["a=/nonexistent", "--out", "x.png"]],
)
def test_bad_arguments_exit_2(argv, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2


def test_an_unknown_metric_exits_2(tmp_path) -> None:
    run = _run(tmp_path, 0, [1.0])
    with pytest.raises(SystemExit) as exc:
        main([f"a={run}", "--out", str(tmp_path / "x.png"), "--metric", "nope"])
    assert exc.value.code == 2
