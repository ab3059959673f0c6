"""History stacks of per-frame embeddings: oldest first, the first frame repeated, never across episodes."""

from __future__ import annotations

import numpy as np
import pytest

from travdata.errors import FeatureSpecError
from travdata.eval.planner import history_embeddings

EPISODE = np.array([0, 0, 0, 0, 1, 1, 1, 1, 1, 1])
FRAME = np.array([0, 1, 2, 3, 0, 1, 2, 3, 4, 5])
PER_FRAME = np.arange(10, dtype=np.float32)[:, None] * np.ones((1, 2), np.float32)
"""Row i embeds to (i, i), so a stack names the rows it was built from."""


def test_history_stack_repeats_the_first_frame_and_stays_in_its_episode() -> None:
    out = history_embeddings(PER_FRAME, EPISODE, FRAME, 3)
    assert out.shape == (10, 6) and out.dtype == np.float32
    assert out[0].tolist() == [0, 0, 0, 0, 0, 0]  # frames -2, -1 repeat frame 0
    assert out[3].tolist() == [1, 1, 2, 2, 3, 3]
    assert out[4].tolist() == [4, 4, 4, 4, 4, 4]  # the second episode never reads the first
    assert out[9].tolist() == [7, 7, 8, 8, 9, 9]


def test_rows_in_any_order_get_the_stacks_of_their_frames() -> None:
    perm = np.random.default_rng(0).permutation(len(EPISODE))
    sorted_out = history_embeddings(PER_FRAME, EPISODE, FRAME, 3)
    shuffled = history_embeddings(PER_FRAME[perm], EPISODE[perm], FRAME[perm], 3)
    np.testing.assert_array_equal(shuffled, sorted_out[perm])


def test_an_episode_whose_frames_do_not_start_at_zero_reads_only_its_own_rows() -> None:
    frame = FRAME + np.where(EPISODE == 1, 5, 0)  # the second episode's frames are 5..10
    out = history_embeddings(PER_FRAME, EPISODE, frame, 3)
    assert out[4].tolist() == [4, 4, 4, 4, 4, 4]
    assert out[6].tolist() == [4, 4, 5, 5, 6, 6]


@pytest.mark.parametrize("history", [0, -1])
def test_history_below_one_is_refused(history: int) -> None:
    with pytest.raises(FeatureSpecError, match="history must be >= 1"):
        history_embeddings(PER_FRAME, EPISODE, FRAME, history)
