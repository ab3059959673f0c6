"""Resampling irregular message streams onto one frame grid, with staleness limits and episode splits.

Pure numpy on integer-nanosecond times, so it is tested without any log. Each role is sampled its own way
(RoleSpec.interpolation in the role table, travdata.io.decode.roles): `nearest` (images), `hold` (last value at
or before the frame), `linear` (between the bracketing samples). A frame is kept only if every role is within
its maximum staleness.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

NS = 1_000_000_000
INF_NS = np.iinfo(np.int64).max


@dataclass
class Stream:
    """One role's samples in time order (after `sort_stream`)."""

    times_ns: np.ndarray
    """(N,) int64."""
    values: dict[str, np.ndarray] = field(default_factory=dict)
    """Feature name -> (N, ...) float array; empty for image roles, whose frames are fetched by index."""
    reordered: int = 0
    """Messages whose time ran backwards and were put back in order."""
    duplicates: int = 0
    """Messages dropped because another had the same time."""


def sort_stream(times_ns: np.ndarray, values: Mapping[str, np.ndarray]) -> tuple[Stream, np.ndarray]:
    """Sort samples by time (stable), dropping exact duplicate times (the later message wins).

    Returns the stream and, for each kept sample, its index in the original order (to fetch images later).
    """
    times_ns = np.asarray(times_ns, dtype=np.int64)
    reordered = int(np.count_nonzero(np.diff(times_ns) < 0)) if times_ns.size > 1 else 0
    order = np.argsort(times_ns, kind="stable")
    t_sorted = times_ns[order]
    keep = np.ones(t_sorted.size, dtype=bool)
    if t_sorted.size > 1:
        keep[:-1] = t_sorted[1:] != t_sorted[:-1]
    kept = order[keep]
    stream = Stream(
        times_ns=t_sorted[keep],
        values={k: np.asarray(v)[kept] for k, v in values.items()},
        reordered=reordered,
        duplicates=int(np.count_nonzero(~keep)),
    )
    return stream, kept


@dataclass(frozen=True)
class FrameGrid:
    """The output grid start, start + 1/fps, ... up to and including end, described without materialising it.

    Frame k is at `start_ns + round(k * period_ns)`. A grid over weeks holds billions of frames; callers ask
    for the few they need (`times`) and count the rest (`count_at_or_before`), so memory never grows with the
    time span.
    """

    start_ns: int
    end_ns: int
    fps: float

    @property
    def period_ns(self) -> float:
        """Frame period in nanoseconds (not rounded)."""
        return NS / self.fps

    @property
    def count(self) -> int:
        """Frames in [start_ns, end_ns]."""
        if self.end_ns < self.start_ns:
            return 0
        return int(np.floor((self.end_ns - self.start_ns) / self.period_ns + 1e-9)) + 1

    def times(self, k: np.ndarray) -> np.ndarray:
        """(N,) int64 times of frames `k` (int array)."""
        return self.start_ns + np.round(np.asarray(k, dtype=np.int64) * self.period_ns).astype(np.int64)

    def count_at_or_before(self, t_ns: np.ndarray) -> np.ndarray:
        """(N,) number of frames at or before each time in `t_ns`, i.e. the index of the first frame after it."""
        t = np.asarray(t_ns, dtype=np.int64)
        n = self.count
        offset = (t - self.start_ns).astype(np.float64)
        k = np.clip(np.floor(offset / self.period_ns + 1e-9).astype(np.int64) + 1, 0, n)
        for _ in range(4):  # the float estimate is off by at most one frame; fix it exactly
            down = (k > 0) & (self.times(np.maximum(k - 1, 0)) > t)
            up = (k < n) & (self.times(np.minimum(k, max(n - 1, 0))) <= t)
            if not (down.any() or up.any()):
                break
            k = k - down + up
        return k


def frame_grid(start_ns: int, end_ns: int, fps: float) -> np.ndarray:
    """Frame times start, start + 1/fps, ... up to and including end (int64 ns), materialised."""
    grid = FrameGrid(start_ns, end_ns, fps)
    return grid.times(np.arange(grid.count))


def active_frames(grid: FrameGrid, all_times_ns: np.ndarray, gap_ns: int) -> tuple[np.ndarray, int]:
    """Indices of the frames of `grid` outside every silence longer than `gap_ns`, and how many fall inside one.

    A silence is an open interval between two consecutive message times (over all topics) further apart than
    `gap_ns`; the frames strictly inside it are counted, never listed, so a week-long gap costs nothing. The
    result is what `~silence_mask(...)` selects on the dense grid, in increasing order.
    """
    n = grid.count
    t = np.unique(np.asarray(all_times_ns, dtype=np.int64))
    if n == 0:
        return np.zeros(0, dtype=np.int64), 0
    holes = np.flatnonzero(np.diff(t) > gap_ns) if t.size > 1 else np.zeros(0, dtype=np.int64)
    first_inside = grid.count_at_or_before(t[holes])
    after_inside = grid.count_at_or_before(t[holes + 1] - 1)
    sizes = np.maximum(after_inside - first_inside, 0)
    first_inside, after_inside = first_inside[sizes > 0], after_inside[sizes > 0]
    starts = np.concatenate([[0], after_inside])
    stops = np.concatenate([first_inside, [n]])
    lengths = np.maximum(stops - starts, 0)
    keep = lengths > 0
    starts, lengths = starts[keep], lengths[keep]
    total = int(lengths.sum())
    # Concatenated aranges: each segment's frames start + 0, 1, ..., length - 1.
    offsets = np.repeat(starts - np.concatenate([[0], np.cumsum(lengths)[:-1]]), lengths)
    return np.arange(total, dtype=np.int64) + offsets, int(sizes.sum())


def sample_nearest(times_ns: np.ndarray, grid_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the nearest sample for each frame, and its distance in ns (ties take the earlier sample)."""
    if times_ns.size == 0:
        return np.full(grid_ns.size, -1), np.full(grid_ns.size, INF_NS)
    right = np.searchsorted(times_ns, grid_ns, side="left")
    left = np.clip(right - 1, 0, times_ns.size - 1)
    right_c = np.clip(right, 0, times_ns.size - 1)
    d_left = np.abs(grid_ns - times_ns[left])
    d_right = np.abs(times_ns[right_c] - grid_ns)
    use_right = d_right < d_left
    idx = np.where(use_right, right_c, left)
    return idx, np.where(use_right, d_right, d_left)


def sample_hold(times_ns: np.ndarray, grid_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the last sample at or before each frame (-1 if none), and its age in ns (INF if none)."""
    idx = np.searchsorted(times_ns, grid_ns, side="right") - 1
    age = np.where(idx >= 0, grid_ns - times_ns[np.clip(idx, 0, None)] if times_ns.size else INF_NS, INF_NS)
    return idx, age.astype(np.int64)


def sample_linear(times_ns: np.ndarray, values: np.ndarray, grid_ns: np.ndarray,
                  angular: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Values interpolated linearly between the bracketing samples, and the staleness in ns.

    Staleness is the larger distance to the two bracketing samples (INF outside the sampled range, where
    nothing is extrapolated), so a frame in a hole of the stream counts as stale. With `angular`, values are
    angles in radians and are unwrapped before and wrapped to (-pi, pi] after interpolating.
    """
    values = np.asarray(values, dtype=np.float64)
    flat = values.reshape(values.shape[0], -1)
    n_frames = grid_ns.size
    if times_ns.size == 0:
        return np.full((n_frames, *values.shape[1:]), np.nan), np.full(n_frames, INF_NS)
    if angular:
        flat = np.unwrap(flat, axis=0)
    right = np.searchsorted(times_ns, grid_ns, side="left")
    exact = (right < times_ns.size) & (times_ns[np.clip(right, 0, times_ns.size - 1)] == grid_ns)
    inside = (right > 0) & (right < times_ns.size)
    r = np.clip(right, 1, max(times_ns.size - 1, 1))
    lo = r - 1
    t0 = times_ns[lo].astype(np.float64)
    t1 = times_ns[np.minimum(r, times_ns.size - 1)].astype(np.float64)
    span = np.where(t1 > t0, t1 - t0, 1.0)
    w = np.clip((grid_ns - t0) / span, 0.0, 1.0)[:, None]
    out = flat[lo] * (1.0 - w) + flat[np.minimum(r, times_ns.size - 1)] * w
    exact_idx = np.clip(right, 0, times_ns.size - 1)
    out = np.where(exact[:, None], flat[exact_idx], out)
    stale = np.maximum(grid_ns - times_ns[lo], times_ns[np.minimum(r, times_ns.size - 1)] - grid_ns)
    stale = np.where(exact, 0, np.where(inside, stale, INF_NS)).astype(np.int64)
    if angular:
        out = (out + np.pi) % (2 * np.pi) - np.pi
        out = np.where(out == -np.pi, np.pi, out)
    return out.reshape(n_frames, *values.shape[1:]), stale


def silence_mask(all_times_ns: np.ndarray, grid_ns: np.ndarray, gap_ns: int) -> np.ndarray:
    """True for frames inside a silence longer than `gap_ns` on every topic (the log stopped, then resumed)."""
    t = np.unique(np.asarray(all_times_ns, dtype=np.int64))
    grid_ns = np.asarray(grid_ns, dtype=np.int64)
    if t.size < 2:
        return np.zeros(grid_ns.size, dtype=bool)
    right = np.searchsorted(t, grid_ns, side="left")  # t[right - 1] < frame <= t[right]
    inner = (right > 0) & (right < t.size)
    r = np.clip(right, 1, t.size - 1)
    return inner & (t[r] - t[r - 1] > gap_ns) & (grid_ns < t[r])


def episode_runs(keep: np.ndarray, split_before: np.ndarray, min_frames: int) -> list[tuple[int, int]]:
    """[start, stop) frame ranges of consecutive kept frames, also split where `split_before` is True.

    Runs shorter than `min_frames` are dropped. Vectorised: cost grows with the number of frames, not runs.
    """
    keep = np.asarray(keep, dtype=bool)
    split = np.asarray(split_before, dtype=bool)
    previous = np.concatenate([[False], keep[:-1]])
    begins = np.flatnonzero(keep & (~previous | split))
    following = np.concatenate([keep[1:], [False]])
    split_next = np.concatenate([split[1:], [False]])
    ends = np.flatnonzero(keep & (~following | split_next)) + 1
    return [(int(a), int(b)) for a, b in zip(begins, ends, strict=True) if b - a >= min_frames]


__all__ = [
    "INF_NS",
    "NS",
    "FrameGrid",
    "Stream",
    "active_frames",
    "episode_runs",
    "frame_grid",
    "sample_hold",
    "sample_linear",
    "sample_nearest",
    "silence_mask",
    "sort_stream",
]
