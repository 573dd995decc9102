#!/usr/bin/env python3
"""Checks the ROS 2 interface package (idl/ros2/segway/msg/*.msg) against idl/segway.idl:
every struct has a .msg of the same name with the same fields, in the same order, of the same
wire type and array length, so that the type names and the CDR layout ROS 2 makes are the
loop's; every constant of the IDL is in one .msg with the same value. Exit 1 naming every
difference; --self-test also checks that a changed field is caught."""
import argparse
import re
import sys
from pathlib import Path

# IDL type -> the wire type (what decides the CDR layout), and the ROS 2 types of that wire type.
IDL_WIRE = {"unsigned long long": "u64", "long long": "i64", "double": "f64", "float": "f32", "unsigned long": "u32",
            "long": "i32", "unsigned short": "u16", "short": "i16", "octet": "u8", "char": "u8", "boolean": "bool"}
ROS_WIRE = {"uint64": "u64", "int64": "i64", "float64": "f64", "float32": "f32", "uint32": "u32", "int32": "i32",
            "uint16": "u16", "int16": "i16", "uint8": "u8", "byte": "u8", "char": "u8", "int8": "i8", "bool": "bool"}


def strip_comments(text):
    return re.sub(r"/\*.*?\*/", "", re.sub(r"//[^\n]*", "", text), flags=re.S)


def idl_structs(text):
    text = strip_comments(text)
    structs = {}
    for name, body in re.findall(r"struct\s+(\w+)\s*\{([^}]*)\}", text):
        fields = []
        for decl in body.split(";"):
            d = " ".join(decl.split())
            if not d:
                continue
            m = re.fullmatch(r"(.*?)\s*(\w+)\s*(?:\[(\d+)\])?", d)
            if not m or m.group(1) not in IDL_WIRE:
                raise SystemExit(f"idl: cannot read field '{d}' of {name}")
            fields.append((m.group(2), IDL_WIRE[m.group(1)], int(m.group(3) or 0)))
        structs[name] = fields
    consts = {n: int(v) for n, v in re.findall(r"const\s+[\w ]+?\s+(\w+)\s*=\s*(-?\d+)\s*;", text)}
    return structs, consts


def msg_fields(text, where):
    fields, consts = [], {}
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        m = re.fullmatch(r"(\w+)(?:\[(\d+)\])?\s+(\w+)\s*(?:=\s*(-?\d+))?", line)
        if not m or m.group(1) not in ROS_WIRE:
            raise SystemExit(f"{where}: cannot read '{line}'")
        if m.group(4) is not None:
            consts[m.group(3)] = int(m.group(4))
        else:
            fields.append((m.group(3), ROS_WIRE[m.group(1)], int(m.group(2) or 0)))
    return fields, consts


def compare(idl_text, msgs):
    """msgs: {name: text}. Returns the differences, in words."""
    structs, idl_consts = idl_structs(idl_text)
    errors, seen_consts = [], {}
    for name, fields in structs.items():
        if name not in msgs:
            errors.append(f"{name}: no {name}.msg")
            continue
        mf, mc = msg_fields(msgs[name], f"{name}.msg")
        seen_consts.update(mc)
        for i in range(max(len(fields), len(mf))):
            a = fields[i] if i < len(fields) else None
            b = mf[i] if i < len(mf) else None
            if a != b:
                errors.append(f"{name} field {i}: IDL {a}, .msg {b}")
    for name in msgs:
        if name not in structs:
            errors.append(f"{name}.msg: no struct {name} in the IDL")
    for c, v in idl_consts.items():
        if seen_consts.get(c) != v:
            errors.append(f"constant {c} = {v}: .msg has {seen_consts.get(c)}")
    return errors


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--root", required=True)
    ap.add_argument("--self-test", action="store_true")
    a = ap.parse_args()
    root = Path(a.root)
    idl = (root / "idl/segway.idl").read_text()
    msgs = {p.stem: p.read_text() for p in sorted((root / "idl/ros2/segway/msg").glob("*.msg"))}
    errors = compare(idl, msgs)
    for e in errors:
        print("check_ros2_msgs:", e)
    if a.self_test:
        changed = dict(msgs)
        changed["PlantState"] = changed["PlantState"].replace("float64 sim_time", "float32 sim_time")
        if not compare(idl, changed):
            print("check_ros2_msgs: self-test: a changed field type was not caught")
            return 1
        swapped = dict(msgs)
        swapped["VoltageCommand"] = swapped["VoltageCommand"].replace("uint64 state_seq\nint64 state_stamp_ns",
                                                                      "int64 state_stamp_ns\nuint64 state_seq")
        if not compare(idl, swapped):
            print("check_ros2_msgs: self-test: swapped fields were not caught")
            return 1
    print(f"check_ros2_msgs: {len(msgs)} messages, {'the same as the IDL' if not errors else f'{len(errors)} differences'}")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
