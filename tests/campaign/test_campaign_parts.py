"""The pure parts of leeway-eval-ray: the eval arguments a shard is given, and the shard
directories a campaign collects (written whole, kept, a second answer checked)."""

import json
import os

import pytest

from leeway_campaign import command, shards


def test_the_output_is_found_and_replaced_in_place_and_form():
    args = ["m.toml", "--seeds", "3", "-o", "out", "--jobs", "2"]
    assert command.output_of(args) == "out"
    assert command.with_output(args, "/tmp/s") == ["m.toml", "--seeds", "3", "-o", "/tmp/s", "--jobs", "2"]
    assert command.with_output(["m", "--output=o"], "x") == ["m", "--output=x"]
    assert command.with_output(["m", "-oo"], "x") == ["m", "-ox"]
    assert command.jobs_of(args) == 2
    with pytest.raises(command.CommandError, match="--jobs"):
        command.jobs_of(["m", "-o", "out"])
    with pytest.raises(command.CommandError, match="no output directory"):
        command.output_of(["m", "--jobs", "1"])
    with pytest.raises(command.CommandError, match="--shard"):
        command.check_no_shard(["m", "--shard", "0/2"])


def manifest(wall):
    return json.dumps({"shard": {"index": 1, "count": 4}, "flights": [1, 5], "fly_wall_s": wall}).encode()


def test_a_shard_is_written_whole_and_a_second_answer_must_agree(tmp_path):
    files = {"shard.json": manifest(1.0), "flights.jsonl": b"a\nb\n", "policies/p.policy": b"P",
             "command.txt": b"leeway eval -o /tmp/x\n"}
    dest = shards.write_shard(str(tmp_path), 1, 4, files)
    assert os.path.basename(dest) == "shard-00001-of-00004"
    assert shards.read_files(dest) == files
    assert sorted(os.listdir(tmp_path)) == ["shard-00001-of-00004"]
    # A rerun: other timing, other temporary directory, the same flights: kept.
    again = dict(files, **{"shard.json": manifest(9.0), "command.txt": b"leeway eval -o /tmp/y\n"})
    assert shards.write_shard(str(tmp_path), 1, 4, again) == dest
    assert shards.read_files(dest) == files
    with pytest.raises(shards.ShardConflict, match="shard 1/4 answered twice with different flights.jsonl"):
        shards.write_shard(str(tmp_path), 1, 4, dict(files, **{"flights.jsonl": b"a\nc\n"}))
