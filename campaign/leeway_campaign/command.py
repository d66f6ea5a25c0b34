"""The `leeway eval` arguments of a campaign: where its output directory is named, and how
many flight workers each shard runs. Pure: lists of words in, lists of words out.

A shard's command is the campaign's with the output directory swapped for the shard's own
directory, in the same place and form, and `--shard K/N` added: `leeway eval merge` takes
both out again and finds every shard's command equal, and equal to the one-machine run's.
"""


class CommandError(ValueError):
    """An argument list a campaign cannot run; the message names the argument."""


def output_of(args):
    """The output directory named by `-o DIR`, `--output DIR`, `--output=DIR` or `-oDIR`."""
    found = None
    for i, a in enumerate(args):
        if a in ("-o", "--output"):
            if i + 1 >= len(args):
                raise CommandError(f"`{a}` is the last argument: give the output directory")
            found = args[i + 1]
        elif a.startswith("--output="):
            found = a[len("--output="):]
        elif a.startswith("-o") and not a.startswith("--"):
            found = a[2:]
    if found is None:
        raise CommandError("the eval arguments name no output directory: add -o OUT")
    return found


def with_output(args, out):
    """`args` with its output directory replaced by `out`, in the same place and form."""
    result = []
    skip = False
    for i, a in enumerate(args):
        if skip:
            skip = False
            continue
        if a in ("-o", "--output"):
            result.extend([a, out])
            skip = True
        elif a.startswith("--output="):
            result.append("--output=" + out)
        elif a.startswith("-o") and not a.startswith("--"):
            result.append("-o" + out)
        else:
            result.append(a)
    return result


def jobs_of(args):
    """`--jobs J` (or `--jobs=J`): the flight workers a shard runs, the CPUs its task asks
    for. Required: without it `leeway eval` would start one worker per core of the node, and
    Ray would place as many tasks again on the same cores."""
    value = None
    for i, a in enumerate(args):
        if a == "--jobs" and i + 1 < len(args):
            value = args[i + 1]
        elif a.startswith("--jobs="):
            value = a[len("--jobs="):]
    if value is None:
        raise CommandError(
            "give --jobs J: each Ray task runs J flight workers and asks Ray for J CPUs"
        )
    try:
        jobs = int(value)
    except ValueError:
        raise CommandError(f"--jobs `{value}`: expected a whole number") from None
    if jobs < 1:
        raise CommandError(f"--jobs `{value}`: expected at least 1")
    return jobs


def check_no_shard(args):
    """A campaign shards itself: a `--shard` of the user's would fly a shard of a shard."""
    for a in args:
        if a == "--shard" or a.startswith("--shard="):
            raise CommandError("--shard: the campaign picks the shards (use --shards N)")
