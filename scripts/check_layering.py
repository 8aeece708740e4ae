#!/usr/bin/python3
"""Checks every #include of the tree against the map in ARCHITECTURE.md.

The map's table "Folders and what they may include" has one row per top folder: the folder, what
it owns, the project folders it may include (`cdkf/...` headers, by the folder whose include/
directory holds them), and the outside libraries it may include. A project header of a folder
not listed, or an outside library not listed, is a violation: it is printed as
`FILE:LINE: FOLDER includes HEADER (OWNER), which ARCHITECTURE.md does not allow` and the
script exits 1. Headers of the C++ and C standard libraries and of POSIX are allowed everywhere
but where the row forbids them (core: no files, clocks, threads or processes).

Usage: check_layering.py [ROOT]     checks the tree at ROOT (default: this script's parent's
                                    parent)
       check_layering.py --self-test  checks that a planted violation of each kind is found
"""
import os
import re
import sys
import tempfile

# Outside libraries by the first component of an angle-bracket include (or its whole name).
LIBRARIES = {
    "Eigen": "Eigen",
    "nlohmann": "nlohmann-json",
    "CLI": "CLI11",
    "dds": "CycloneDDS",
    "sqlite3.h": "SQLite",
    "libpq-fe.h": "libpq",
    "zlib.h": "zlib",
    "openssl": "OpenSSL",
    "torch": "libtorch",
    "ATen": "libtorch",
    "c10": "libtorch",
    "benchmark": "GoogleBenchmark",
    "gtest": "GoogleTest",
    "gmock": "GoogleTest",
    "pybind11": "pybind11",
}
# Standard headers that do I/O or read the clock: kept out of core (STYLE.md: time enters as
# data; no files, clocks or logging).
IO_HEADERS = {
    "fstream", "iostream", "istream", "ostream", "sstream", "filesystem", "chrono", "thread",
    "ctime", "time.h", "unistd.h", "fcntl.h", "dirent.h", "poll.h", "signal.h", "spawn.h",
    "pthread.h", "malloc.h",
}
SOURCE_SUFFIXES = (".h", ".hpp", ".cpp", ".cc")
SKIP_DIRS = {".git", "build", "build-fuzz", "out", "node_modules"}
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')


def parse_map(path):
    """Rows of the table under the heading 'Folders and what they may include'."""
    rows = {}
    in_section = False
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("#"):
                in_section = "Folders and what they may include" in line
                continue
            if not in_section or not line.startswith("|"):
                continue
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if len(cells) < 4 or cells[0] in ("folder", "") or set(cells[0]) <= set("-: "):
                continue
            folder = cells[0].strip("`/ ")

            def names(cell):
                cell = re.sub(r"\(.*?\)", "", cell)
                return {n.strip("` ") for n in cell.split(",") if n.strip("` ") not in ("", "-", "—")}

            rows[folder] = {"may": names(cells[2]), "libraries": names(cells[3]),
                            "io": "no I/O" not in cells[3]}
    if not rows:
        raise SystemExit(f"{path}: no table under a heading 'Folders and what they may include'")
    return rows


def owners(root, folders):
    """cdkf/<name> -> the folder whose include/cdkf holds <name>."""
    owner = {"version": "cmake"}  # cdkf/version.h, generated from cmake/version.h.in
    for folder in folders:
        inc = os.path.join(root, folder, "include", "cdkf")
        if os.path.isdir(inc):
            for entry in os.listdir(inc):
                owner[entry.removesuffix(".h") if entry.endswith(".h") else entry] = folder
    return owner


def quoted_owner(root, tops, top, dirpath, header):
    """The folder a quoted include resolves to: beside the including file or in its own folder
    (None: its own), else the first other top folder that holds that path (at its root, in src/,
    or in a sub-folder of its root), as an include directory of a linked target provides it."""
    if os.path.exists(os.path.join(dirpath, header)):
        return None
    for base in (os.path.join(root, top), os.path.join(root, top, "src")):
        if os.path.exists(os.path.join(base, header)):
            return None
    for other in tops:
        base = os.path.join(root, other)
        for candidate in [os.path.join(base, header), os.path.join(base, "src", header)] + [
                os.path.join(base, d, header) for d in sorted(os.listdir(base))
                if os.path.isdir(os.path.join(base, d)) and d not in SKIP_DIRS]:
            if os.path.exists(candidate):
                return other
    return None


def check(root):
    rows = parse_map(os.path.join(root, "ARCHITECTURE.md"))
    owner = owners(root, rows)
    problems = []
    tops = sorted(d for d in os.listdir(root)
                  if os.path.isdir(os.path.join(root, d)) and d not in SKIP_DIRS)
    for top in tops:
        has_sources = any(n.endswith(SOURCE_SUFFIXES)
                          for _, dirs, files in os.walk(os.path.join(root, top)) for n in files)
        if not has_sources:
            continue
        if top not in rows:
            problems.append(f"{top}/: a folder with C++ sources that ARCHITECTURE.md does not map")
            continue
        row = rows[top]
        for dirpath, dirs, files in os.walk(os.path.join(root, top)):
            dirs[:] = [d for d in dirs if d not in SKIP_DIRS]
            for name in sorted(files):
                if not name.endswith(SOURCE_SUFFIXES):
                    continue
                path = os.path.join(dirpath, name)
                rel = os.path.relpath(path, root)
                with open(path, encoding="utf-8", errors="replace") as f:
                    for number, line in enumerate(f, 1):
                        m = INCLUDE.match(line)
                        if not m:
                            continue
                        header = m.group(2)
                        if header.startswith("cdkf/"):
                            first = header.split("/")[1]
                            key = first.removesuffix(".h") if first.endswith(".h") else first
                            of = owner.get(key)
                            if of is None:
                                problems.append(f"{rel}:{number}: {header} is in no folder's "
                                                "include/cdkf")
                            elif of != top and of not in row["may"]:
                                problems.append(f"{rel}:{number}: {top} includes {header} "
                                                f"({of}), which ARCHITECTURE.md does not allow")
                            continue
                        if m.group(1) != "<":
                            of = quoted_owner(root, tops, top, dirpath, header)
                            if of is not None and of != top and of not in row["may"]:
                                problems.append(f"{rel}:{number}: {top} includes \"{header}\" "
                                                f"({of}), which ARCHITECTURE.md does not allow")
                            continue
                        first = header.split("/")[0]
                        library = LIBRARIES.get(first)
                        if library is not None:
                            if library not in row["libraries"]:
                                problems.append(f"{rel}:{number}: {top} includes <{header}> "
                                                f"({library}), which ARCHITECTURE.md does not "
                                                "allow")
                        elif not row["io"] and (header in IO_HEADERS or first == "sys"):
                            problems.append(f"{rel}:{number}: {top} includes <{header}> (I/O or "
                                            "the clock), which ARCHITECTURE.md keeps out of it")
    return problems


def self_test():
    """A planted violation of each kind must be found; the real tree's map must parse."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with tempfile.TemporaryDirectory() as tmp:
        with open(os.path.join(here, "ARCHITECTURE.md"), encoding="utf-8") as src:
            text = src.read()
        with open(os.path.join(tmp, "ARCHITECTURE.md"), "w", encoding="utf-8") as dst:
            dst.write(text)
        rows = parse_map(os.path.join(tmp, "ARCHITECTURE.md"))
        for folder in rows:
            os.makedirs(os.path.join(tmp, folder, "src"), exist_ok=True)
        os.makedirs(os.path.join(tmp, "storage", "include", "cdkf", "storage"), exist_ok=True)
        os.makedirs(os.path.join(tmp, "core", "include", "cdkf", "tracker"), exist_ok=True)
        planted = {
            "core/src/a.cpp": '#include "cdkf/storage/run_store.h"\n',
            "core/src/b.cpp": "#include <sqlite3.h>\n",
            "core/src/c.cpp": "#include <fstream>\n",
            "transport/src/d.cpp": "#include <sqlite3.h>\n",
            "client/e.cpp": '#include "cdkf/nowhere/x.h"\n',
            "extra/f.cpp": "#include <vector>\n",
            "client/rpc.h": "#pragma once\n",
            "server/src/g.cpp": '#include "rpc.h"\n',
            "storage/src/ok.cpp": '#include "cdkf/tracker/tracker.h"\n#include <sqlite3.h>\n',
        }
        for rel, body in planted.items():
            os.makedirs(os.path.dirname(os.path.join(tmp, rel)), exist_ok=True)
            with open(os.path.join(tmp, rel), "w", encoding="utf-8") as f:
                f.write(body)
        found = check(tmp)
        expected = ["core/src/a.cpp:1", "core/src/b.cpp:1", "core/src/c.cpp:1",
                    "transport/src/d.cpp:1", "client/e.cpp:1", "extra/",
                    "server/src/g.cpp:1"]
        missing = [e for e in expected if not any(p.startswith(e) for p in found)]
        wrong = [p for p in found if p.startswith("storage/src/ok.cpp")]
        if missing or wrong:
            print("self-test failed: not found:", missing, "wrongly found:", wrong, found)
            return 1
        print(f"self-test: the {len(expected)} planted violations were found, the allowed "
              "includes were not")
        return 0


def main(argv):
    if len(argv) > 1 and argv[1] == "--self-test":
        return self_test()
    root = argv[1] if len(argv) > 1 else os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    problems = check(root)
    for p in problems:
        print(p)
    if problems:
        print(f"{len(problems)} includes break the map in ARCHITECTURE.md")
        return 1
    print("every include follows the map in ARCHITECTURE.md")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
