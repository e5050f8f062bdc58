"""Ray glue: connecting to a cluster (or starting a local Ray), and the benchmark's episodes as Ray tasks.

Ray is the ``cluster`` extra and is imported only inside these functions: the core package, the env and
the plain CLI paths never import it (``tests/rl/test_cluster.py`` checks ``sys.modules``).

Addresses (``--ray`` of the benchmark, ``--address`` of the sweeps):

- ``local``: start a Ray instance on this machine with its node address 127.0.0.1 and no dashboard.
  Ray still listens on every interface of the machine: on a shared or exposed machine, run it in a
  network namespace that has only ``lo`` (``unshare -n sh -c 'ip link set lo up && exec ...'``, as root).
- ``auto``: the running cluster this machine is a node of (``ray start`` was run here).
- ``ray://host:port``: a cluster through Ray Client (its head's client server, port 10001 by default).
- ``host:port``: a cluster's GCS address (``ray start --head`` prints it; port 6379 by default).
"""

from __future__ import annotations

import os
import re
import tempfile
from dataclasses import replace
from pathlib import Path

__all__ = ["LOCAL", "RAY_ENV", "check_address", "connect", "ray_runner", "model_files"]

#: The address that means "start a local Ray instance".
LOCAL = "local"
#: Set (unless already set) before Ray starts: no usage report is sent anywhere.
RAY_ENV = {"RAY_USAGE_STATS_ENABLED": "0"}
_HOST_PORT = re.compile(r"(ray://)?[A-Za-z0-9_.\-]+:[0-9]{1,5}|\[[0-9A-Fa-f:]+\]:[0-9]{1,5}")


def address_argument(text: str) -> str:
    """An argparse ``type`` for a Ray address (:func:`check_address`): a bad one is a usage error naming it."""
    import argparse

    try:
        return check_address(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def check_address(address: str) -> str:
    """``address`` if Ray can take it (see the module docstring), else a ValueError naming the forms."""
    if address in (LOCAL, "auto") or _HOST_PORT.fullmatch(address):
        return address
    raise ValueError(
        f"invalid Ray address {address!r}: use 'auto', 'ray://host:port', 'host:port', or no address for a local Ray instance"
    )


def connect(address: str = LOCAL, num_cpus: int | None = None) -> bool:
    """Connect this process to Ray at ``address`` (``local``: start one of ``num_cpus`` CPUs on 127.0.0.1,
    without dashboard). Returns whether this call connected (then the caller shuts Ray down), False if
    Ray was already initialised here."""
    from sarf_gym._utils.optional import require

    check_address(address)
    for key, value in RAY_ENV.items():
        os.environ.setdefault(key, value)
    ray = require("ray", "cluster", "Running on Ray")
    if ray.is_initialized():
        return False
    if address == LOCAL:
        ray.init(num_cpus=num_cpus, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
    else:
        ray.init(address=address, log_to_driver=False)
    return True


def model_files(path) -> dict[str, bytes]:
    """The files of a saved agent directory, to send to a node that does not have them."""
    return {p.name: p.read_bytes() for p in sorted(Path(path).iterdir()) if p.is_file()}


def _run_remote(episode, keep: bool, files: dict[str, bytes] | None, factories: dict):
    """A Ray task: one episode; a trained agent is unpacked into a private temporary directory."""
    from sarf_gym.evaluation.benchmark import register_factories, run_episode

    register_factories(factories)
    if files is None:
        return run_episode(episode, keep)
    with tempfile.TemporaryDirectory(prefix="sarf-agent-") as tmp:
        for name, data in files.items():
            (Path(tmp) / name).write_bytes(data)
        return run_episode(replace(episode, model=tmp), keep)


def ray_runner(tasks, address: str = LOCAL, num_cpus: int | None = None):
    """Run ``(episode, keep_trajectory)`` tasks as Ray tasks of one CPU each; yields ``(index, result)`` as
    they finish (the runner interface of :func:`sarf_gym.evaluation.benchmark.run_episodes`)."""
    import ray

    from sarf_gym.evaluation.benchmark import agent_factories

    started = connect(address, num_cpus)
    try:
        factories = ray.put(agent_factories([episode for episode, _ in tasks]))
        models = {path: ray.put(model_files(path)) for path in dict.fromkeys(e.model for e, _ in tasks if e.model)}
        remote = ray.remote(num_cpus=1, max_retries=2)(_run_remote)
        pending = {
            remote.remote(episode, keep, models.get(episode.model), factories): i for i, (episode, keep) in enumerate(tasks)
        }
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            yield pending.pop(done[0]), ray.get(done[0])
    finally:
        if started:
            ray.shutdown()
