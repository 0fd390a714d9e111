"""The two seed derivations of phyplan_envs.seeding are frozen: committed results depend on them.

The expected words were computed with the code each derivation replaced (the harness's
``SeedSequence([base, SPLITS.index(split), index, *task.encode()])`` with ``SPLITS = ("dev", "test")``,
and realism's ``SeedSequence(seed, spawn_key=(zlib.crc32(task_name.encode()),))``).
"""
import pytest

from phyplan_envs import seeding


def test_split_ids_are_frozen():
    assert seeding.SPLIT_IDS == {"dev": 0, "test": 1}


@pytest.mark.parametrize("base, task, split, index, words, env_seed_word", [
    (2026, "Launch", "dev", 0, [2252611923, 960082452], 3295900110),
    (2026, "Ricochet", "test", 7, [1418348190, 1119943116], 1942639164),
    (5, "Bridge", "test", 41, [2907612588, 3468169365], 1389754608),
])
def test_benchmark_context_sequence_is_the_harness_stream(base, task, split, index, words, env_seed_word):
    sequence = seeding.benchmark_context_sequence(base, task, split, index)
    assert sequence.generate_state(2).tolist() == words
    assert sequence.spawn(1)[0].generate_state(1).tolist() == [env_seed_word]  # the context's env seed


def test_benchmark_context_sequence_refuses_an_unknown_split():
    with pytest.raises(ValueError, match=r"split must be one of \('dev', 'test'\), got 'train'"):
        seeding.benchmark_context_sequence(2026, "Launch", "train", 0)


@pytest.mark.parametrize("seed, task, words, first_context_words", [
    (3, "Bridge", [4256953488, 2719483642], [840568653, 3067149928]),
    (0, "Ricochet", [2035666175, 1358003460], [1988502287, 1274546323]),
    (123456789, "Slide", [3223816024, 1801557372], [4062353610, 3453168633]),
])
def test_env_context_root_is_the_realistic_settings_stream(seed, task, words, first_context_words):
    root = seeding.env_context_root(seed, task)
    assert root.generate_state(2).tolist() == words
    assert root.spawn(1)[0].generate_state(2).tolist() == first_context_words
