"""Replay buffers (offline and online share one class) and the sampler that mixes them at a given ratio.

Buffers hold numpy arrays; the sampler draws indices with its own seeded numpy generator and hands the
learner a `Batch` of torch tensors with a mask saying which rows came from the offline buffer (SAC + BC
clones only those).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.numpy import load_file, save_file

from travdata.errors import CheckpointError

FIELDS = ("obs", "action", "reward", "next_obs", "next_action", "done")
"""The arrays of a transition, in order: o, a, r, o', a', done."""


@dataclass(frozen=True)
class Batch:
    """A minibatch of transitions as float32 tensors; row i is (o, a, r, o', a', done, offline)."""

    obs: torch.Tensor
    """(B, obs_dim) observations."""
    action: torch.Tensor
    """(B, action_dim) actions in [-1, 1]."""
    reward: torch.Tensor
    """(B,) rewards."""
    next_obs: torch.Tensor
    """(B, obs_dim) next observations."""
    next_action: torch.Tensor
    """(B, action_dim) the behaviour policy's next action (kept for SARSA-style uses; SAC ignores it)."""
    done: torch.Tensor
    """(B,) 1.0 where o' is terminal (no bootstrap), else 0.0."""
    offline: torch.Tensor
    """(B,) 1.0 where the row came from the offline buffer."""

    def __len__(self) -> int:
        return self.obs.shape[0]

    def slice(self, start: int, stop: int) -> Batch:
        """Rows [start, stop) as a new batch (views, no copy)."""
        return Batch(*(getattr(self, f)[start:stop] for f in (*FIELDS, "offline")))


class ReplayBuffer:
    """A fixed-capacity ring buffer of transitions; used for both the offline and the online data."""

    def __init__(self, obs_dim: int, action_dim: int, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"ReplayBuffer capacity must be >= 1, got {capacity}")
        self.obs_dim, self.action_dim, self.capacity = obs_dim, action_dim, capacity
        self._data = {
            "obs": np.zeros((capacity, obs_dim), np.float32),
            "action": np.zeros((capacity, action_dim), np.float32),
            "reward": np.zeros((capacity,), np.float32),
            "next_obs": np.zeros((capacity, obs_dim), np.float32),
            "next_action": np.zeros((capacity, action_dim), np.float32),
            "done": np.zeros((capacity,), np.float32),
        }
        self._size = 0
        self._next = 0

    def __len__(self) -> int:
        return self._size

    def add(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: float,
        next_obs: np.ndarray,
        done: bool,
        next_action: np.ndarray | None = None,
    ) -> None:
        """Append one transition, overwriting the oldest when full."""
        self.add_many(
            obs[None],
            action[None],
            np.asarray([reward]),
            next_obs[None],
            np.asarray([done]),
            None if next_action is None else next_action[None],
        )

    def add_many(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        next_obs: np.ndarray,
        done: np.ndarray,
        next_action: np.ndarray | None = None,
    ) -> None:
        """Append N transitions given as arrays with a leading N axis (shapes as in `Batch`)."""
        n = obs.shape[0]
        if next_action is None:
            next_action = np.zeros((n, self.action_dim), np.float32)
        values = {
            "obs": obs, "action": action, "reward": reward,
            "next_obs": next_obs, "next_action": next_action, "done": done,
        }  # fmt: skip
        for name, value in values.items():
            want = self._data[name].shape[1:]
            if value.shape != (n, *want):
                raise ValueError(f"ReplayBuffer.add_many: {name} has shape {value.shape}, want {(n, *want)}")
        idx = (self._next + np.arange(n)) % self.capacity
        for name, value in values.items():
            self._data[name][idx] = value
        self._next = int((self._next + n) % self.capacity)
        self._size = min(self.capacity, self._size + n)

    def get(self, idx: np.ndarray) -> dict[str, np.ndarray]:
        """The transitions at integer indices `idx` (each < len(self)) as a dict of arrays."""
        return {name: arr[idx] for name, arr in self._data.items()}

    def get_field(self, name: str, idx: np.ndarray) -> np.ndarray:
        """One field (a name in FIELDS) at integer indices `idx` of any shape: shape idx.shape + field's."""
        return self._data[name][idx]

    def save(self, path: Path) -> None:
        """Write the stored transitions to a safetensors file (ring order is kept)."""
        tensors = {name: np.ascontiguousarray(arr[: self._size]) for name, arr in self._data.items()}
        meta = {"capacity": str(self.capacity), "next": str(self._next)}
        save_file(tensors, str(path), metadata=meta)

    @classmethod
    def load(cls, path: Path) -> ReplayBuffer:
        """Read a buffer written by `save` (safetensors: no code runs while loading)."""
        try:
            from safetensors import safe_open

            with safe_open(str(path), framework="numpy") as f:
                meta = f.metadata() or {}
            tensors = load_file(str(path))
            obs_dim, action_dim = tensors["obs"].shape[1], tensors["action"].shape[1]
            buf = cls(obs_dim, action_dim, int(meta["capacity"]))
        except (OSError, KeyError, ValueError, IndexError) as err:
            raise CheckpointError(f"{path}: not a travdata replay buffer ({err}); re-save it.") from err
        size = tensors["obs"].shape[0]
        for name in FIELDS:
            buf._data[name][:size] = tensors[name]
        buf._size, buf._next = size, int(meta["next"])
        return buf


def batch_from_arrays(arrays: dict[str, np.ndarray], offline: np.ndarray, device: str = "cpu") -> Batch:
    """Wrap numpy transition arrays (keys as in FIELDS) and the offline mask as a tensor `Batch`."""
    return Batch(
        *(torch.as_tensor(arrays[name], device=device) for name in FIELDS),
        torch.as_tensor(offline.astype(np.float32), device=device),
    )


class MixedSampler:
    """Draws batches with a fixed share from an offline buffer and the rest from an online buffer.

    `offline_ratio` is the fraction of rows from the offline buffer (RLPD: 0.5, vanilla SAC: 0.0, BC: 1.0);
    the count per batch is round(ratio * size), so the split is exact and the same for every batch.
    """

    def __init__(
        self,
        offline: ReplayBuffer | None,
        online: ReplayBuffer | None,
        offline_ratio: float,
        seed: int,
        device: str = "cpu",
    ) -> None:
        if not 0.0 <= offline_ratio <= 1.0:
            raise ValueError(f"offline_ratio must lie in [0, 1], got {offline_ratio}")
        if offline_ratio > 0.0 and offline is None:
            raise ValueError("offline_ratio > 0 needs an offline buffer")
        if offline_ratio < 1.0 and online is None:
            raise ValueError("offline_ratio < 1 needs an online buffer")
        self.offline, self.online, self.offline_ratio, self.device = offline, online, offline_ratio, device
        self.rng = np.random.default_rng(seed)

    def split(self, size: int) -> tuple[int, int]:
        """(offline rows, online rows) of a batch of `size` rows."""
        n_off = round(self.offline_ratio * size)
        return n_off, size - n_off

    def sample(self, size: int) -> Batch:
        """A batch of `size` rows: offline rows first, then online rows, uniformly drawn with replacement."""
        return self.sample_updates(size, 1)

    def sample_updates(self, batch_size: int, utd_ratio: int) -> Batch:
        """`utd_ratio` minibatches of `batch_size` stacked into one batch (each keeps the offline share).

        One index draw per buffer covers all minibatches, and each field is gathered and handed to torch
        once: minibatch i is rows [i * batch_size, (i + 1) * batch_size), offline rows first within it.
        """
        n_off, n_on = self.split(batch_size)
        draws = []
        for buf, n, which in ((self.offline, n_off, "offline"), (self.online, n_on, "online")):
            if n == 0:
                continue
            assert buf is not None  # guaranteed by the ratio checks in __init__
            if len(buf) == 0:
                raise ValueError(f"cannot sample {n} rows from an empty {which} buffer")
            draws.append((buf, self.rng.integers(0, len(buf), size=(utd_ratio, n))))
        arrays = {}
        for name in FIELDS:
            # (utd, n_off + n_on, ...) flattened: the minibatches stay contiguous and in order
            rows = [buf.get_field(name, idx) for buf, idx in draws]
            arrays[name] = np.concatenate(rows, axis=1).reshape(batch_size * utd_ratio, *rows[0].shape[2:])
        offline = np.zeros((utd_ratio, batch_size), np.float32)
        offline[:, :n_off] = 1.0
        return batch_from_arrays(arrays, offline.reshape(-1), self.device)

    def rng_state(self) -> dict[str, Any]:
        """The generator state as JSON-ready data (for checkpoints)."""
        return self.rng.bit_generator.state

    def set_rng_state(self, state: dict[str, Any]) -> None:
        """Restore a state from `rng_state`."""
        self.rng.bit_generator.state = state


__all__ = ["FIELDS", "Batch", "MixedSampler", "ReplayBuffer", "batch_from_arrays"]
