import pytest

from furuta_gym.seeds import (
    EVALUATION_SEEDS,
    MAX_TRAINING_ENVS,
    TRAINING_SEEDS,
    check_evaluation_seeds,
    check_training_seeds,
    training_seed,
)


def test_the_ranges_are_disjoint_and_training_seeds_stay_in_theirs():
    assert EVALUATION_SEEDS.stop == TRAINING_SEEDS.start and TRAINING_SEEDS.stop == 2**32
    for seed in (0, 1, 2, 127, 128, 10_000):
        # The defaults' checkpoints (a fifth of the budget) and resumes at any step count.
        for done in (0, 100_000, 300_000, 400_000, 10**8, 2**40):
            first = training_seed(seed, done)
            check_training_seeds(first, MAX_TRAINING_ENVS)
            assert first not in EVALUATION_SEEDS
    # v1 reseeded a resumed run with seed + steps: at 300,000 steps, the operator scenario's
    # episodes 0-3 (seeds 300000-300003). Now the seeds differ per run seed and per resume.
    assert training_seed(0, 300_000) != 300_000
    assert training_seed(0, 0) != training_seed(1, 0) != training_seed(0, 1)
    with pytest.raises(ValueError, match=">= 0"):
        training_seed(-1)


def test_checks_name_the_range_left():
    with pytest.raises(ValueError, match="reserved training range"):
        check_training_seeds(300_000, 4)
    with pytest.raises(ValueError, match="reserved training range"):
        check_training_seeds(TRAINING_SEEDS.stop - 2, 4)
    with pytest.raises(ValueError, match="n_envs"):
        check_training_seeds(TRAINING_SEEDS.start, 0)
    check_evaluation_seeds(300_000, 50)
    with pytest.raises(ValueError, match="reserved for training"):
        check_evaluation_seeds(TRAINING_SEEDS.start - 10, 50, "scenario x")
