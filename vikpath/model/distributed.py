"""Several GPUs through ``torchrun``: one process per GPU, gradients averaged
by DistributedDataParallel. Without torchrun's environment everything here
is a no-op and training runs in one process.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class ProcessGroup:
    rank: int = 0
    world_size: int = 1
    local_rank: int = 0

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def active(self) -> bool:
        return self.world_size > 1


def start(device_type: str) -> ProcessGroup:
    """Join torchrun's process group when launched by it (WORLD_SIZE > 1)."""
    world_size = int(os.environ.get("WORLD_SIZE", "1"))
    if world_size <= 1:
        return ProcessGroup()
    import torch.distributed as dist

    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    if device_type == "cuda":
        torch.cuda.set_device(local_rank)
    if not dist.is_initialized():
        dist.init_process_group("nccl" if device_type == "cuda" else "gloo")
    return ProcessGroup(dist.get_rank(), dist.get_world_size(), local_rank)


def wrap(model: torch.nn.Module, group: ProcessGroup, device: torch.device, *, find_unused: bool):
    if not group.active:
        return model
    from torch.nn.parallel import DistributedDataParallel

    ids = [device.index] if device.type == "cuda" else None
    return DistributedDataParallel(model, device_ids=ids, find_unused_parameters=find_unused)


def average(value: float, group: ProcessGroup, device: torch.device) -> float:
    """Mean of a number over all processes (for validation figures)."""
    if not group.active:
        return value
    import torch.distributed as dist

    tensor = torch.tensor([value], dtype=torch.float64, device=device)
    dist.all_reduce(tensor)
    return float(tensor) / group.world_size


def broadcast_module(module: torch.nn.Module, group: ProcessGroup) -> None:
    """Copy rank 0's parameters and buffers to every process (after a KAN
    grid update, which each process would otherwise do on its own batch)."""
    if not group.active:
        return
    import torch.distributed as dist

    with torch.no_grad():
        for tensor in list(module.parameters()) + list(module.buffers()):
            dist.broadcast(tensor.data, src=0)


def barrier(group: ProcessGroup) -> None:
    if group.active:
        import torch.distributed as dist

        dist.barrier()


def stop(group: ProcessGroup) -> None:
    if group.active:
        import torch.distributed as dist

        dist.destroy_process_group()
