#!/usr/bin/env python3
"""The figures of the code's house, to compare before and after a redesign:

- lines of Rust by top-level folder, by `src/` module and by `sitl/src/` module;
- functions over 60 and over 100 lines (name, file, length), those in tests marked;
- file circles: within each crate, the graph of the paths between its files (`use` trees and
  paths in code, `crate::…`, `super::…`, `self::…` or from a child module; a name a module
  re-exports is followed to the file that defines it, and a module's `pub use` of its own
  descendants is its facade, no edge; not in comments, strings or test code), and every
  strongly connected component of more than one file;
- module cycles: the graph of the same paths between the top-level modules of the `leeway`
  library (`src/mdp`, `src/mission`, ...; test code left out), and every strongly connected
  component of more than one module: a lower floor that reaches up into a higher one;
- the README's length, and docs/'s.

Plain python3, no packages. Without arguments it prints the figures and exits 0.

With `--check`, it is the test command's ratchet on the house's debt: it exits 1 naming every
file circle, every module cycle and every function over CHECKED lines outside test code that
`scripts/house-debt.txt` does not list (new debt), and every listed one that is gone (paid
debt: take its line out, so the list only shrinks). File parsers (one long `match` over a
format's fields) are listed there as `parser`, which is allowed; the rest is debt to pay.

    scripts/house.py            (from anywhere inside the repository)
    scripts/house.py --check
"""
import collections
import os
import re
import subprocess
import sys

LONG, VERY_LONG = 60, 100
# The longest a function outside test code may be, file parsers aside (`--check`).
CHECKED = 80
DEBT_FILE = "scripts/house-debt.txt"


# --- Reading Rust: tokens with line numbers, comments and literals skipped -----------------

IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*|[0-9][A-Za-z0-9_.]*")
RAW_STRING = re.compile(r'(?:br|r)(#*)"')


def tokens(src):
    """(text, line) of every identifier, number and punctuation token of a Rust source, with
    comments (nested block comments too), strings, raw strings and char literals left out.
    `::` and `->` are one token each; a lifetime is one token starting with a quote."""
    out, i, line, n = [], 0, 1, len(src)
    while i < n:
        c = src[i]
        if c == "\n":
            line += 1
            i += 1
        elif c.isspace():
            i += 1
        elif src.startswith("//", i):
            j = src.find("\n", i)
            i = n if j < 0 else j
        elif src.startswith("/*", i):
            depth, i = 1, i + 2
            while i < n and depth:
                if src.startswith("/*", i):
                    depth, i = depth + 1, i + 2
                elif src.startswith("*/", i):
                    depth, i = depth - 1, i + 2
                else:
                    line += src[i] == "\n"
                    i += 1
        elif c == '"' or (c == "b" and src.startswith('b"', i)):
            i += 1 if c == '"' else 2
            while i < n and src[i] != '"':
                if src[i] == "\\":
                    i += 1
                line += i < n and src[i] == "\n"
                i += 1
            i += 1
        elif RAW_STRING.match(src, i) and not (i and (src[i - 1].isalnum() or src[i - 1] == "_")):
            m = RAW_STRING.match(src, i)
            close = '"' + m.group(1)
            j = src.find(close, m.end())
            j = n if j < 0 else j + len(close)
            line += src.count("\n", i, j)
            i = j
        elif c == "'":
            if src.startswith("\\", i + 1):  # '\n', '\'', '\u{..}'
                j = src.find("'", i + 3)
                i = n if j < 0 else j + 1
            elif i + 2 < n and src[i + 2] == "'":  # 'x'
                i += 3
            else:  # a lifetime or a label
                m = IDENT.match(src, i + 1)
                end = m.end() if m else i + 1
                out.append((src[i:end], line))
                i = end
        else:
            m = IDENT.match(src, i)
            if m:
                out.append((m.group(0), line))
                i = m.end()
            elif src.startswith("::", i) or src.startswith("->", i) or src.startswith("=>", i):
                out.append((src[i : i + 2], line))
                i += 2
            else:
                out.append((c, line))
                i += 1
    return out


def matching(toks, k, open_, close):
    """The index of the token closing the bracket opened at `toks[k]`."""
    depth = 0
    for j in range(k, len(toks)):
        if toks[j][0] == open_:
            depth += 1
        elif toks[j][0] == close:
            depth -= 1
            if depth == 0:
                return j
    return len(toks) - 1


def self_type(toks, k, body):
    """The type an `impl` at `toks[k]` (its block opening at `body`) is for: after `for` if it
    implements a trait, else after the impl's own generics; its last path segment."""
    j = k + 1
    if toks[j][0] == "<":
        j = matching(toks, j, "<", ">") + 1
    head = [t for t, _ in toks[j:body]]
    if "where" in head:
        head = head[: head.index("where")]
    if "for" in head:
        head = head[len(head) - head[::-1].index("for") :]
    if "<" in head:
        head = head[: head.index("<")]
    names = [t for t in head if IDENT.fullmatch(t) and t not in ("dyn", "mut")]
    return names[-1] if names else "?"


def is_test_attribute(toks, k):
    """Whether the attribute opening at `toks[k]` (`#`) is `#[test]`, `#[x::test]` or
    `#[cfg(test)]`."""
    if k + 1 >= len(toks) or toks[k + 1][0] != "[":
        return False
    inner = [t for t, _ in toks[k + 2 : matching(toks, k + 1, "[", "]")]]
    return inner[-1:] == ["test"] or inner[:4] == ["cfg", "(", "test", ")"]


Function = collections.namedtuple("Function", "name first last test")


def items(toks):
    """The `fn`s of a file (name qualified by its impl or trait, first and last line, whether
    it is test code), the modules it declares (`mod x;`, with whether under cfg(test)), and
    the paths outside test code it names (`a::b…`, `crate::…`, `super::…`, `self::…`, `use`
    trees expanded), each with the inline modules around it and whether it is a `pub use`."""
    fns, declared, paths = [], [], []
    stack = []  # (kind, name, test) per open brace
    pending = None  # what the next `{` opens
    test_attr = False
    k = 0
    while k < len(toks):
        t = toks[k][0]
        inside_test = any(s[2] for s in stack)
        if t == "#" and is_test_attribute(toks, k):
            test_attr = True
        elif t == "fn" and k + 1 < len(toks) and IDENT.fullmatch(toks[k + 1][0]):
            j = k + 2
            depth = 0  # the body's `{` (or a declaration's `;`) outside the parameters
            while j < len(toks):
                u = toks[j][0]
                if u in ("(", "["):
                    depth += 1
                elif u in (")", "]"):
                    depth -= 1
                elif depth == 0 and u in ("{", ";"):
                    break
                j += 1
            owner = stack[-1][1] if stack and stack[-1][0] in ("impl", "trait") else None
            name = (owner + "::" if owner else "") + toks[k + 1][0]
            test = test_attr or inside_test
            if j < len(toks) and toks[j][0] == "{":
                end = matching(toks, j, "{", "}")
                fns.append(Function(name, toks[k][1], toks[end][1], test))
                stack.append(("fn", name, test))
                k = j + 1
                test_attr = False
                continue
            k = j
            test_attr = False
        elif t in ("impl", "trait"):  # never a signature's `impl Trait`: those are skipped
            j = k + 1
            while j < len(toks) and toks[j][0] not in ("{", ";"):
                j += 1
            if j < len(toks) and toks[j][0] == "{":
                name = self_type(toks, k, j) if t == "impl" else toks[k + 1][0]
                pending = (t, name, test_attr or inside_test)
                k = j
                test_attr = False
                continue
        elif t == "mod" and k + 2 < len(toks) and IDENT.fullmatch(toks[k + 1][0]):
            if toks[k + 2][0] == ";":
                declared.append((toks[k + 1][0], test_attr or inside_test))
                test_attr = False
            elif toks[k + 2][0] == "{":
                test = test_attr or inside_test or toks[k + 1][0] == "tests"
                pending = ("mod", toks[k + 1][0], test)
                test_attr = False
                k += 2
                continue
        elif t == "use" and k + 1 < len(toks):
            before = [u for u, _ in toks[max(0, k - 5) : k]]  # `pub use`, `pub(crate) use`
            public = before[-1:] == ["pub"] or (before[-1:] == [")"] and "pub" in before)
            if not inside_test:
                inline = [s[1] for s in stack if s[0] == "mod"]
                for path in expand_path(toks, k + 1):
                    paths.append((inline, path, public))
            while k < len(toks) and toks[k][0] != ";":
                k += 1
            test_attr = False
        elif IDENT.fullmatch(t) and k + 1 < len(toks) and toks[k + 1][0] == "::":
            if (k == 0 or toks[k - 1][0] != "::") and not inside_test:
                inline = [s[1] for s in stack if s[0] == "mod"]
                for path in expand_path(toks, k):
                    paths.append((inline, path, False))
        if t == "{":
            stack.append(pending or ("block", None, False))
            pending = None
        elif t == "}":
            if stack:
                stack.pop()
        elif t == ";":
            test_attr = False
        k += 1
    return fns, declared, paths


def expand_path(toks, k):
    """The full paths of the path (or `use` tree) starting at `toks[k]`: `crate::a::{b, c::D}`
    is `crate::a::b` and `crate::a::c::D`."""
    def tree(j, prefix):
        out = []
        while j < len(toks):
            u = toks[j][0]
            if u == "{":
                end = matching(toks, j, "{", "}")
                j += 1
                while j < end:
                    sub, j = tree(j, prefix)
                    out += sub
                    if toks[j][0] == ",":
                        j += 1
                return out, end + 1
            if IDENT.fullmatch(u) or u == "*":
                prefix = prefix + [u]
                if j + 1 < len(toks) and toks[j + 1][0] == "::":
                    j += 2
                    continue
                return out + [prefix], j + 1
            return out + [prefix], j
        return out + [prefix], j

    paths, _ = tree(k, [])
    return [p for p in paths if p]


# --- The repository ------------------------------------------------------------------------


def tracked(pattern):
    out = subprocess.run(["git", "ls-files", pattern], capture_output=True, text=True, check=True)
    return out.stdout.split()


def read(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


_ITEMS = {}


def file_items(path):
    """[`items`] of a file, read and tokenised once."""
    if path not in _ITEMS:
        _ITEMS[path] = items(tokens(read(path)))
    return _ITEMS[path]


def crate_roots(files):
    """The files that start a crate: libraries, binaries, integration tests, benches, examples,
    fuzz targets."""
    targets = ("tests", "benches", "examples")
    roots = []
    for f in files:
        parts = ["."] * 3 + f.split("/")
        parent, grandparent = parts[-2], parts[-3]
        if parent in targets + ("bin", "fuzz_targets"):
            roots.append(f)  # a test, bench, example, binary or fuzz target of one file
        elif parts[-1] in ("lib.rs", "main.rs") and (parent == "src" or grandparent in targets):
            roots.append(f)  # a crate's root, or a target of its own folder
    return roots


def module_files(root, test=False):
    """{module path (tuple) → (file, test)} of the crate starting at `root`, by its `mod x;`
    declarations."""
    mods = {(): (root, test)}
    todo = [((), root, test)]
    while todo:
        path, f, test = todo.pop()
        _, declared, _ = file_items(f)
        d = os.path.dirname(f)
        base = os.path.basename(f)
        owns_folder = base in ("lib.rs", "main.rs", "mod.rs") or f == root
        here = d if owns_folder else os.path.join(d, base[:-3])
        for name, is_test in declared:
            for cand in (os.path.join(here, name + ".rs"), os.path.join(here, name, "mod.rs")):
                if os.path.exists(cand):
                    mods[path + (name,)] = (cand, test or is_test)
                    todo.append((path + (name,), cand, test or is_test))
                    break
    return mods


def resolve(mods, module, inline, path, reexports=None):
    """The module (a key of `mods`) a path from `module` (inside the inline modules `inline`)
    reaches: the longest prefix that names a file's module, then on through that module's
    `pub use` of the next name (`reexports`); None for a path that leaves the crate or does
    not start at a module (another crate, a type, an enum's variant)."""
    where = list(module) + inline
    head, rest = path[0], path[1:]
    if head == "crate":
        where = []
    elif head not in ("super", "self"):
        if tuple(where) + (head,) not in mods:
            return None
        rest = path
    elif head == "super":
        where = where[:-1]
        while rest and rest[0] == "super":
            where, rest = where[:-1], rest[1:]
    full = tuple(where) + tuple(rest)
    for n in range(len(full), -1, -1):
        if full[:n] in mods:
            found = full[:n]
            if reexports and n < len(full) and (found, full[n]) in reexports:
                return reexports[(found, full[n])]
            return found
    return ()


def strongly_connected(graph):
    """Tarjan's strongly connected components of {node: set(nodes)}."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


# --- The figures ---------------------------------------------------------------------------


def lines_of(path):
    return read(path).count("\n")


def table(rows, head):
    widths = [max(len(str(r[i])) for r in rows + [head]) for i in range(len(head))]
    numeric = [all(isinstance(r[i], int) for r in rows) for i in range(len(head))]
    fmt = "  ".join(("%%%ds" if numeric[i] else "%%-%ds") % w for i, w in enumerate(widths))
    print(("  " + fmt % tuple(head)).rstrip())
    for r in rows:
        print(("  " + fmt % tuple(r)).rstrip())


def lines_section(rs):
    print("== Lines of Rust (%d files, %d lines)" % (len(rs), sum(lines_of(f) for f in rs)))
    for title, prefix in (
        ("by top-level folder", ""),
        ("by src/ module", "src/"),
        ("by sitl/src/ module", "sitl/src/"),
    ):
        count, files = collections.Counter(), collections.Counter()
        for f in rs:
            if f.startswith(prefix):
                rest = f[len(prefix) :].split("/")
                key = rest[0] + ("/" if len(rest) > 1 else "")
                count[key] += lines_of(f)
                files[key] += 1
        print("-- " + title)
        table([(k, files[k], count[k]) for k, _ in count.most_common()], ("", "files", "lines"))
    print()


def functions_section(rs, test_files):
    found = []
    for f in rs:
        fns, _, _ = file_items(f)
        test_file = f in test_files or f.startswith(
            ("tests/", "sitl/tests/", "benches/", "sitl/benches/")
        )
        for it in fns:
            length = it.last - it.first + 1
            if length > LONG:
                found.append((length, it.name, "%s:%d" % (f, it.first), it.test or test_file))
    found.sort(key=lambda r: (-r[0], r[2]))
    for limit in (VERY_LONG, LONG):
        over = [r for r in found if r[0] > limit]
        code = [r for r in over if not r[3]]
        print("== Functions over %d lines: %d (%d outside tests)" % (limit, len(over), len(code)))
    print("-- every function over %d lines (longest first; 'test': test or benchmark code)" % LONG)
    rows = [(n, length, where, "test" if t else "") for length, n, where, t in found]
    table(rows, ("name", "lines", "file:line", ""))
    print()


def module_paths(mods):
    """(module, module it reaches or None) for every path outside test code in the crate's
    modules `mods`. What each module re-exports (`pub use a::X`: X is a's) is followed to
    where it lives; a module's `pub use` of its own descendants is its facade, no
    dependency; of anything else, an import like any other."""
    reexports = {}
    for _ in range(3):  # re-exports of re-exports
        for module, (f, _) in mods.items():
            for inline, path, public in file_items(f)[2]:
                if public and not inline and path[-1] != "*":
                    reached = resolve(mods, module, inline, path, reexports)
                    if reached not in (None, module):
                        reexports[(module, path[-1])] = reached
    for module, (f, _) in mods.items():
        yield module, None
        for inline, path, public in file_items(f)[2]:
            reached = resolve(mods, module, inline, path, reexports)
            facade = public and reached is not None and reached[: len(module)] == module
            yield module, (None if facade else reached)


def module_cycles_section(found_cycles=None):
    """Prints the cycles between the top-level modules of the `leeway` library (`src/`):
    strongly connected components of more than one module over the paths outside test code
    (a module's own files and test files left out). Returns them as sorted names joined by
    spaces; `found_cycles`, when given, collects them too."""
    if found_cycles is None:
        found_cycles = []
    mods = module_files("src/lib.rs")
    graph = collections.defaultdict(set)
    for module, reached in module_paths(mods):
        if not module or mods[module][1]:
            continue
        graph[module[0]]
        if reached and reached[0] != module[0] and not mods[reached][1]:
            graph[module[0]].add(reached[0])
    comps = [c for c in strongly_connected(graph) if len(c) > 1]
    found_cycles.extend(" ".join(sorted(c)) for c in comps)
    print("== Module cycles (top-level modules of src/ that reach each other): %d" % len(comps))
    for c in comps:
        print("  %d modules: %s" % (len(c), ", ".join(c)))
    print()
    return found_cycles


def circles_section(rs, found_circles=None):
    """Prints the circles; returns the files of test code. `found_circles`, when given,
    collects each circle as its sorted file names joined by spaces."""
    if found_circles is None:
        found_circles = []
    roots = crate_roots(rs)
    total = 0
    print("== File circles (strongly connected components of more than one file, per crate)")
    test_files = set()
    for root in sorted(roots):
        mods = module_files(root, test=root.startswith(("tests/", "sitl/tests/")))
        test_files |= {f for f, t in mods.values() if t}
        if len(mods) < 2:
            continue
        graph = collections.defaultdict(set)
        for module, reached in module_paths(mods):
            f = mods[module][0]
            graph[f]
            if reached is not None and mods[reached][0] != f:
                graph[f].add(mods[reached][0])
        comps = [c for c in strongly_connected(graph) if len(c) > 1]
        found_circles.extend(" ".join(sorted(c)) for c in comps)
        total += len(comps)
        for c in comps:
            print("  %s: %d files: %s" % (root, len(c), ", ".join(c)))
    print("  %d in all" % total)
    print()
    return test_files


def readme_section():
    readme = lines_of("README.md") if os.path.exists("README.md") else 0
    docs = sorted(f for f in tracked("docs/*.md"))
    docs_lines = sum(lines_of(f) for f in docs)
    print("== README.md: %d lines; docs/: %d files, %d lines" % (readme, len(docs), docs_lines))


def long_functions(rs, test_files, limit):
    """(name, file) of every function over `limit` lines outside test code."""
    out = []
    for f in rs:
        if f in test_files or f.startswith(("tests/", "sitl/tests/", "benches/", "sitl/benches/")):
            continue
        for it in file_items(f)[0]:
            if not it.test and it.last - it.first + 1 > limit:
                out.append((it.name, f, it.last - it.first + 1))
    return out


def read_debt(path):
    """{("circle", files) | ("long", name file) → kind} from the debt file: lines
    `circle FILE FILE...`, `long NAME FILE` or `parser NAME FILE`; `#` starts a comment."""
    debt = {}
    with open(path, encoding="utf-8") as fh:
        for n, line in enumerate(fh, 1):
            words = line.split("#", 1)[0].split()
            if not words:
                continue
            kind, rest = words[0], words[1:]
            if kind == "circle" and len(rest) >= 2:
                debt[("circle", " ".join(sorted(rest)))] = kind
            elif kind == "modules" and len(rest) >= 2:
                debt[("modules", " ".join(sorted(rest)))] = kind
            elif kind in ("long", "parser") and len(rest) == 2:
                debt[("long", " ".join(rest))] = kind
            else:
                raise SystemExit("%s:%d: expected `circle FILE FILE...`, `long NAME FILE` or "
                                 "`parser NAME FILE`, got %r" % (path, n, line.strip()))
    return debt


def check(rs):
    """The ratchet: new circles and long functions fail, and so does debt that is paid but
    still listed."""
    import io, contextlib
    circles = []
    with contextlib.redirect_stdout(io.StringIO()):
        test_files = circles_section(rs, circles)
        cycles = module_cycles_section()
    found = {("circle", c): None for c in circles}
    found.update({("modules", c): None for c in cycles})
    lengths = {}
    for name, f, length in long_functions(rs, test_files, CHECKED):
        found[("long", "%s %s" % (name, f))] = None
        lengths["%s %s" % (name, f)] = length
    debt = read_debt(DEBT_FILE)
    new = [k for k in found if k not in debt]
    paid = [k for k in debt if k not in found]
    for kind, what in sorted(new):
        if kind == "circle":
            print("new file circle: %s (break it, or list it in %s)" % (what, DEBT_FILE))
        elif kind == "modules":
            print("new module cycle: %s (a lower module reaches up; move what it needs down)" % what)
        else:
            print("new function over %d lines: %s (%d lines; shorten it)" % (CHECKED, what, lengths[what]))
    for kind, what in sorted(paid):
        print("paid: %s %s is gone; take its line out of %s" % (debt[(kind, what)], what, DEBT_FILE))
    owed = sum(1 for k, v in debt.items() if v != "parser" and k in found)
    print("house check: %d new, %d paid and still listed, %d debts owed, %d parsers allowed"
          % (len(new), len(paid), owed, sum(1 for v in debt.values() if v == "parser")))
    return 1 if new or paid else 0


def main():
    top = subprocess.run(
        ["git", "rev-parse", "--show-toplevel"], capture_output=True, text=True, check=True
    ).stdout.strip()
    os.chdir(top)
    rs = [f for f in tracked("*.rs") if os.path.exists(f)]
    if sys.argv[1:] == ["--check"]:
        return check(rs)
    if sys.argv[1:]:
        print("usage: scripts/house.py [--check]", file=sys.stderr)
        return 2
    lines_section(rs)
    test_files = circles_section(rs)
    module_cycles_section()
    functions_section(rs, test_files)
    readme_section()
    return 0


if __name__ == "__main__":
    sys.exit(main())
