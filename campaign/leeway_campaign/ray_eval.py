"""`leeway-eval-ray`: a `leeway eval` campaign on a Ray cluster.

    leeway-eval-ray [--address ray://HOST:PORT] [--shards N] [--leeway PATH] [--cwd DIR]
                    [--shard-dir DIR] [--max-retries R] -- MISSION EVAL-ARGS... --jobs J -o OUT

The matrix is split into N shards by case number (`leeway eval --shard K/N`: each shard a set
of rows and seeds), one Ray task per shard asking for J CPUs. A task runs `leeway eval ...
--shard K/N` on its node, in `--cwd` (a path every node sees: the binaries, the mission and
its files are read there, docs/campaigns.md), into a temporary directory of its own, and
returns the shard's files; the driver writes each into `--shard-dir` as it arrives (progress
on stderr) and at the end runs `leeway eval merge` into OUT: the files `leeway eval
EVAL-ARGS -o OUT` writes on one machine, byte for byte.

A worker lost mid-campaign (the process, or its node) fails its task, and Ray runs it again
(`--max-retries`, default 3); the lost attempt returned nothing, and a shard answered twice
must be the same bytes (leeway_campaign.shards), so no flight is counted twice. A task whose
`leeway eval` fails (bad input) is not retried: the campaign stops with its error. Shards
already in `--shard-dir` from an earlier run of the same campaign are not flown again.
"""

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time

from . import command, shards

DESCRIPTION = __doc__.split("\n\n")[2]


def die_with_parent():
    """In the child, before exec: be killed when the Ray worker that started it dies (Linux),
    so a lost worker leaves no flight running on."""
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, signal.SIGKILL)
    except OSError:
        pass


class ShardFailed(RuntimeError):
    """`leeway eval --shard` exited non-zero."""


def fly_shard(leeway, cwd, eval_args, index, count):
    """The task: fly one shard on this node, return its files."""
    with tempfile.TemporaryDirectory(prefix="leeway-shard-") as tmp:
        out = os.path.join(tmp, shards.name(index, count))
        argv = [leeway, "eval", *command.with_output(eval_args, out), "--shard", f"{index}/{count}"]
        proc = subprocess.run(
            argv,
            cwd=cwd,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            preexec_fn=die_with_parent,
        )
        if proc.returncode != 0:
            tail = proc.stderr.decode(errors="replace").strip().splitlines()[-5:]
            raise ShardFailed(
                f"shard {index}/{count}: `leeway eval` exited {proc.returncode} on "
                f"{os.uname().nodename}: " + " | ".join(tail)
            )
        return index, shards.read_files(out)


def parse(argv):
    p = argparse.ArgumentParser(prog="leeway-eval-ray", description=DESCRIPTION)
    p.add_argument(
        "--address",
        help="the cluster: ray://HOST:PORT (Ray Client), HOST:PORT or auto (a node of it), "
        "local (start one here); default: $RAY_ADDRESS, else a local one",
    )
    p.add_argument("--shards", type=int, help="shards (tasks); default: 4 per task slot of the cluster")
    p.add_argument("--leeway", default="leeway", help="the leeway binary, as every node finds it")
    p.add_argument("--cwd", default=os.getcwd(), help="working directory of every task (default: here)")
    p.add_argument("--shard-dir", help="where the shards are collected (default: OUT.shards)")
    p.add_argument("--max-retries", type=int, default=3, help="reruns of a task whose worker was lost")
    p.add_argument("eval_args", nargs=argparse.REMAINDER, help="-- then the `leeway eval` arguments")
    a = p.parse_args(argv)
    if a.eval_args and a.eval_args[0] == "--":
        a.eval_args = a.eval_args[1:]
    if not a.eval_args:
        p.error("give the `leeway eval` arguments after --")
    if a.shards is not None and a.shards < 1:
        p.error("--shards: expected at least 1")
    return a


def connect(address):
    import ray

    kwargs = {"log_to_driver": False}
    if address == "local":
        ray.init(**kwargs)
    elif address:
        ray.init(address=address, **kwargs)
    else:
        ray.init(**kwargs)
    return ray


def campaign(a, log=sys.stderr):
    """Run the campaign; returns the merge's exit code."""
    command.check_no_shard(a.eval_args)
    out = command.output_of(a.eval_args)
    jobs = command.jobs_of(a.eval_args)
    shard_dir = a.shard_dir or (out.rstrip("/") + ".shards")
    ray = connect(a.address)
    slots = max(1, int(ray.cluster_resources().get("CPU", 1) // jobs))
    count = a.shards or 4 * slots
    task = ray.remote(num_cpus=jobs, max_retries=a.max_retries, retry_exceptions=False)(fly_shard)
    todo = [k for k in range(count) if not shards.is_whole(os.path.join(shard_dir, shards.name(k, count)))]
    print(
        f"leeway-eval-ray: {count} shards ({count - len(todo)} already in {shard_dir}) on "
        f"{slots} task slot(s) of {jobs} CPU(s)",
        file=log,
        flush=True,
    )
    t0 = time.monotonic()
    pending = [task.remote(a.leeway, a.cwd, a.eval_args, k, count) for k in todo]
    done = count - len(todo)
    flights = 0
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        index, files = ray.get(ready[0])
        shards.write_shard(shard_dir, index, count, files)
        done += 1
        flights += files.get("flights.jsonl", b"").count(b"\n")
        print(
            f"shard {index}/{count} done: {done}/{count} shards, {flights} flights flown "
            f"in {time.monotonic() - t0:.1f} s",
            file=log,
            flush=True,
        )
    ray.shutdown()
    dirs = [os.path.join(shard_dir, shards.name(k, count)) for k in range(count)]
    merge = [a.leeway, "eval", "merge", *dirs, "-o", out]
    return subprocess.run(merge, cwd=a.cwd).returncode


def main(argv=None):
    a = parse(sys.argv[1:] if argv is None else argv)
    try:
        return campaign(a)
    except (command.CommandError, shards.ShardConflict, ShardFailed) as e:
        print(f"leeway-eval-ray: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
