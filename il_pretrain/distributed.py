"""Data-parallel behaviour cloning under ``torchrun``: which rank this process is, and the
few collective calls ``bc.py`` needs.

``torchrun --nproc_per_node=N -m plantrl.cli train-bc ...`` sets ``WORLD_SIZE``, ``RANK`` and
the rendezvous variables; without them ``Ranks.from_env()`` is a single process and nothing
collective happens. CPU ranks talk over gloo, CUDA ranks over NCCL.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed as dist


@dataclass(frozen=True)
class Ranks:
    rank: int = 0
    world: int = 1

    @property
    def main(self) -> bool:
        """Rank 0 alone writes the run folder (config, checkpoints, TensorBoard)."""
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world > 1

    @classmethod
    def from_env(cls, device: torch.device) -> Ranks:
        """The ranks ``torchrun`` describes, the process group started; one process without it."""
        world = int(os.environ.get("WORLD_SIZE", "1"))
        if world <= 1:
            return cls()
        if not dist.is_initialized():
            dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
        return cls(dist.get_rank(), dist.get_world_size())

    def shard(self, idx: torch.Tensor) -> torch.Tensor:
        """This rank's contiguous part of a global batch (parts differ by at most one sample)."""
        return torch.tensor_split(idx, self.world)[self.rank] if self.distributed else idx

    def sum(self, x: torch.Tensor) -> torch.Tensor:
        """``x`` summed over the ranks (a copy; ``x`` itself when there is one rank)."""
        if not self.distributed:
            return x
        out = x.detach().clone()
        dist.all_reduce(out)
        return out

    def end(self) -> None:
        """Leaves the process group (at the end of a command run under torchrun)."""
        if self.distributed and dist.is_initialized():
            dist.destroy_process_group()

    def broadcast_int(self, value: int) -> int:
        """Rank 0's ``value`` on every rank: the step count that rank 0's timing fixed."""
        if not self.distributed:
            return value
        t = torch.tensor([value], dtype=torch.long)
        dist.broadcast(t, src=0)
        return int(t.item())
