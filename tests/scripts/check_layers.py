#!/usr/bin/env python3
"""The math's layers hold: each folder of common/ that is a layer includes only the layers below
it, and none of them reaches DDS, the config, logging or the services.

    model -> analysis -> control -> sim -> studies
    model -> hardware -> studies
    model -> identify

    check_layers.py --root DIR [--self-test]

--self-test also checks that a forbidden include is caught (a file written to a temporary copy
of one layer). Exit 0 when every include follows the layers, 1 with each offence named."""
import argparse
import pathlib
import re
import shutil
import sys
import tempfile

ALLOWED = {
    "model": {"model"},
    "analysis": {"model", "analysis"},
    "control": {"model", "analysis", "control"},
    "sim": {"model", "analysis", "control", "sim"},
    "hardware": {"model", "hardware"},
    "studies": {"model", "analysis", "control", "sim", "hardware", "studies"},
    "identify": {"model", "identify"},
}
# Folders of common/ that hold I/O, DDS or the services: none of the math may include them.
OUTSIDE = re.compile(r'#include\s*[<"](dds|config|logging|service|observe|mcap|rt|loop|fastdds|fastrtps|spdlog|yaml-cpp)/')
LOCAL = re.compile(r'#include\s*"([a-z_]+)/[^"]+"')


def offences(common: pathlib.Path):
    found = []
    for layer, allowed in ALLOWED.items():
        folder = common / layer
        if not folder.is_dir():
            found.append(f"{folder}: the layer's folder is missing")
            continue
        for f in sorted(folder.iterdir()):
            if f.suffix not in (".h", ".cpp"):
                continue
            for n, line in enumerate(f.read_text().splitlines(), 1):
                if OUTSIDE.search(line):
                    found.append(f"{f.relative_to(common.parent)}:{n}: {layer} includes outside the math: {line.strip()}")
                m = LOCAL.search(line)
                if m and m.group(1) in ALLOWED and m.group(1) not in allowed:
                    found.append(f"{f.relative_to(common.parent)}:{n}: {layer} may not include {m.group(1)} "
                                 f"(it may include {', '.join(sorted(allowed))}): {line.strip()}")
    return found


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--root", required=True)
    ap.add_argument("--self-test", action="store_true")
    a = ap.parse_args()
    common = pathlib.Path(a.root) / "common"
    found = offences(common)
    for f in found:
        print(f)
    if a.self_test:
        with tempfile.TemporaryDirectory() as tmp:
            copy = pathlib.Path(tmp) / "common"
            for layer in ALLOWED:
                shutil.copytree(common / layer, copy / layer)
            (copy / "analysis" / "cycle.h").write_text('#include "control/control_law.h"\n')
            (copy / "model" / "io.cpp").write_text('#include "config/config.h"\n')
            caught = offences(copy)
            if not any("cycle.h" in c for c in caught) or not any("io.cpp" in c for c in caught):
                print("self-test: a forbidden include was not caught")
                return 1
    print(f"layers: {'ok' if not found else str(len(found)) + ' offences'}")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
