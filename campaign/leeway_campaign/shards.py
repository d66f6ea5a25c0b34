"""The shard directories a campaign collects: each task's files written under a temporary
name and renamed into place when whole (a driver killed halfway leaves no directory that
looks complete), a shard already there kept (a campaign run again flies only what is
missing), and a shard answered twice accepted only when both answers are the same bytes (a
flight is a function of its seed: a task rerun after a lost worker gives the same lines).
"""

import json
import os
import shutil
import tempfile


class ShardConflict(RuntimeError):
    """Two answers for one shard that differ."""


def name(index, count):
    """The directory of shard `index` of `count`."""
    return f"shard-{index:05d}-of-{count:05d}"


def is_whole(path):
    """A finished shard directory: its manifest is the last file a shard writes."""
    return os.path.isfile(os.path.join(path, "shard.json"))


def read_files(path):
    """Every file under `path`, as {relative path: bytes}."""
    files = {}
    for root, _dirs, names in os.walk(path):
        for n in names:
            full = os.path.join(root, n)
            with open(full, "rb") as f:
                files[os.path.relpath(full, path)] = f.read()
    return files


def comparable(rel, data):
    """What must agree between two answers of one shard: every byte of the flights, the wind
    sample and the policies; of the manifest all but the timing; not `command.txt` (it names
    the task's own temporary directory)."""
    if data is None or rel == "command.txt":
        return None if rel == "command.txt" else data
    if rel == "shard.json":
        manifest = json.loads(data)
        manifest.pop("fly_wall_s", None)
        manifest.pop("workers", None)
        return manifest
    return data


def write_shard(parent, index, count, files):
    """Write one shard's files as `parent/NAME`, atomically; if it is there already, check the
    new answer is the same bytes (else ShardConflict, naming the shard and the file) and keep
    it. Returns the directory."""
    dest = os.path.join(parent, name(index, count))
    if is_whole(dest):
        old = read_files(dest)
        for rel in sorted(set(old) | set(files)):
            if comparable(rel, old.get(rel)) != comparable(rel, files.get(rel)):
                raise ShardConflict(
                    f"shard {index}/{count} answered twice with different {rel} ({dest})"
                )
        return dest
    os.makedirs(parent, exist_ok=True)
    staging = tempfile.mkdtemp(prefix=f".{name(index, count)}.partial-", dir=parent)
    try:
        for rel, data in files.items():
            full = os.path.join(staging, rel)
            os.makedirs(os.path.dirname(full), exist_ok=True)
            with open(full, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
        os.rename(staging, dest)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return dest
