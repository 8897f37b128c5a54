#!/usr/bin/env python3
"""Golden MAVLink 2 frames for the tests of src/vigil/mavlink, derived from the XML definitions.

An independent second derivation of what the C++ codec does (stdlib only, shares no code with it):
it reads the message definitions (common.xml and the files it includes), orders each message's
fields for the wire (non-extension fields by type size, largest first, stable; extensions after,
in XML order), computes CRC_EXTRA and the payload lengths, and builds whole frames from field
values: little-endian payload, trailing zero bytes cut (one byte kept), CRC-16/MCRF4XX over the
frame after the start marker and then CRC_EXTRA.

usage: mavlink_golden.py [--spec SPEC] [--table | --cpp | --corpus DIR]
  --spec SPEC   the folder of common.xml (default ../shared/spec/mavlink beside the repository)
  --table       the known messages: id, name, CRC_EXTRA, min and max payload length (default)
  --cpp         the C++ block that src/vigil/mavlink/messages_test.cc embeds between its
                "BEGIN generated" and "END generated" lines (table + frames)
  --corpus DIR  write seed inputs of fuzz/mavlink_fuzz.cc into DIR (fuzz/corpus/mavlink_fuzz)
"""
import os
import re
import struct
import sys
import textwrap
import xml.etree.ElementTree as ET

WANTED = ["HEARTBEAT", "SYSTEM_TIME", "GPS_RAW_INT", "SCALED_IMU", "SCALED_PRESSURE", "ATTITUDE",
          "GLOBAL_POSITION_INT", "VFR_HUD", "VISION_POSITION_ESTIMATE", "HIGHRES_IMU", "TIMESYNC",
          "GPS_INPUT", "HOME_POSITION", "NAMED_VALUE_INT", "STATUSTEXT", "AIRSPEED", "GLOBAL_POSITION_SENSOR",
          "ODOMETRY"]

# XML type -> (struct format character, size in bytes)
TYPES = {
    "char": ("c", 1), "int8_t": ("b", 1), "uint8_t": ("B", 1), "int16_t": ("h", 2),
    "uint16_t": ("H", 2), "int32_t": ("i", 4), "uint32_t": ("I", 4), "int64_t": ("q", 8),
    "uint64_t": ("Q", 8), "float": ("f", 4), "double": ("d", 8),
}


class Field:
    def __init__(self, element, extension):
        raw = element.get("type")
        # HEARTBEAT.mavlink_version has the "magic" type uint8_t_mavlink_version: a uint8_t on the
        # wire and in the checksum seed.
        if raw == "uint8_t_mavlink_version":
            raw = "uint8_t"
        self.count = None
        if "[" in raw:
            raw, count = raw.rstrip("]").split("[")
            self.count = int(count)
        self.type = raw
        self.name = element.get("name")
        self.extension = extension
        self.size = TYPES[raw][1]


class Message:
    def __init__(self, element):
        self.id = int(element.get("id"))
        self.name = element.get("name")
        self.fields = []  # XML order
        extension = False
        for child in element:
            if child.tag == "extensions":
                extension = True
            elif child.tag == "field":
                self.fields.append(Field(child, extension))
        base = [f for f in self.fields if not f.extension]
        # sorted() is stable: equal sizes keep the XML order.
        self.wire = sorted(base, key=lambda f: -f.size) + [f for f in self.fields if f.extension]
        self.min_length = sum(f.size * (f.count or 1) for f in base)
        self.max_length = sum(f.size * (f.count or 1) for f in self.fields)
        self.crc_extra = crc_extra(self)


def x25(data, crc=0xFFFF):
    """CRC-16/MCRF4XX, bit by bit (the C++ side works byte-wise with the MAVLink formulation)."""
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0x8408 if crc & 1 else crc >> 1
    return crc


def crc_extra(message):
    seed = (message.name + " ").encode()
    for f in message.wire:
        if f.extension:
            continue
        seed += (f.type + " " + f.name + " ").encode()
        if f.count is not None:
            seed += bytes([f.count])
    crc = x25(seed)
    return (crc & 0xFF) ^ (crc >> 8)


def load(spec_dir, name="common.xml", seen=None):
    seen = set() if seen is None else seen
    if name in seen:
        return {}
    seen.add(name)
    root = ET.parse(os.path.join(spec_dir, name)).getroot()
    messages = {}
    for include in root.findall("include"):
        messages.update(load(spec_dir, include.text.strip(), seen))
    for element in root.iter("message"):
        messages[element.get("name")] = Message(element)
    return messages


def payload(message, values):
    out = b""
    for f in message.wire:
        fmt = "<" + TYPES[f.type][0]
        value = values.get(f.name)
        if f.count is None:
            out += struct.pack(fmt, value if value is not None else (b"\0" if f.type == "char" else 0))
        elif f.type == "char":
            text = (value or "").encode()
            out += text + bytes(f.count - len(text))
        else:
            items = list(value or []) + [0] * (f.count - len(value or []))
            out += b"".join(struct.pack(fmt, v) for v in items)
    assert len(out) == message.max_length
    return out


def frame_v2(message, body, seq, sysid, compid, incompat=0, signature=b""):
    n = len(body)
    while n > 1 and body[n - 1] == 0:
        n -= 1
    body = body[:n]
    head = bytes([n, incompat, 0, seq, sysid, compid]) + message.id.to_bytes(3, "little")
    crc = x25(head + body + bytes([message.crc_extra]))
    return b"\xfd" + head + body + crc.to_bytes(2, "little") + signature


def frame_v1(message, body, seq, sysid, compid):
    body = body[:message.min_length]  # MAVLink 1 carries no extensions and is never truncated
    head = bytes([len(body), seq, sysid, compid, message.id])
    crc = x25(head + body + bytes([message.crc_extra]))
    return b"\xfe" + head + body + crc.to_bytes(2, "little")


# Distinctive, non-zero values for every field (extensions included). Floats are dyadic so that
# the float on the wire is exactly the literal on both sides.
FULL = {
    "HEARTBEAT": dict(type=1, autopilot=12, base_mode=0x81, custom_mode=0x01020304,
                      system_status=4, mavlink_version=3),
    "SYSTEM_TIME": dict(time_unix_usec=1767225600123456, time_boot_ms=987654321),
    "GPS_RAW_INT": dict(time_usec=1234567890123, fix_type=3, lat=473977420, lon=85455940,
                        alt=488250, eph=121, epv=180, vel=2250, cog=35999, satellites_visible=14,
                        alt_ellipsoid=535125, h_acc=1500, v_acc=2500, vel_acc=300, hdg_acc=120000,
                        yaw=18000),
    "SCALED_IMU": dict(time_boot_ms=4000000001, xacc=-12, yacc=34, zacc=-1003, xgyro=5, ygyro=-6,
                       zgyro=7, xmag=210, ymag=-45, zmag=420, temperature=2350),
    "SCALED_PRESSURE": dict(time_boot_ms=123456, press_abs=1013.25, press_diff=1.5,
                            temperature=2150, temperature_press_diff=-325),
    "ATTITUDE": dict(time_boot_ms=77777, roll=0.125, pitch=-0.0625, yaw=3.140625, rollspeed=0.5,
                     pitchspeed=-0.25, yawspeed=0.03125),
    "GLOBAL_POSITION_INT": dict(time_boot_ms=3600000, lat=-338688197, lon=1512092955, alt=58000,
                                relative_alt=-1250, vx=1520, vy=-230, vz=45, hdg=27000),
    "VFR_HUD": dict(airspeed=22.5, groundspeed=24.75, heading=271, throttle=63, alt=512.5,
                    climb=-1.25),
    "VISION_POSITION_ESTIMATE": dict(usec=9876543210, x=10.5, y=-20.25, z=-100.125, roll=0.015625,
                                     pitch=-0.5, yaw=1.75,
                                     covariance=[0.5 + i / 8 for i in range(21)], reset_counter=9),
    "HIGHRES_IMU": dict(time_usec=5000000000001, xacc=0.25, yacc=-0.5, zacc=-9.8125,
                        xgyro=0.0078125, ygyro=-0.015625, zgyro=0.03125, xmag=0.21875,
                        ymag=-0.046875, zmag=0.4375, abs_pressure=954.75, diff_pressure=3.125,
                        pressure_alt=512.5, temperature=21.5, fields_updated=0x1FFF, id=2),
    "TIMESYNC": dict(tc1=-123456789012345, ts1=987654321098765, target_system=42,
                     target_component=190),
    "GPS_INPUT": dict(time_usec=1700000000000000, gps_id=1, ignore_flags=0x00A0,
                      time_week_ms=345600000, time_week=2390, fix_type=3, lat=473977420,
                      lon=85455940, alt=488.25, hdop=0.75, vdop=1.25, vn=12.5, ve=-3.25, vd=0.5,
                      speed_accuracy=0.375, horiz_accuracy=1.5, vert_accuracy=2.5,
                      satellites_visible=17, yaw=9000),
    "HOME_POSITION": dict(latitude=473977420, longitude=85455940, altitude=488250, x=1.5,
                          y=-2.25, z=-0.125, q=[0.5, 0.5, -0.5, 0.5], approach_x=-50.5,
                          approach_y=10.25, approach_z=-15.75, time_usec=1700000000250000),
    "NAMED_VALUE_INT": dict(time_boot_ms=424242, name="feat_count", value=-73),
    "STATUSTEXT": dict(severity=4, text="vigil: GPS spoofing suspected", id=515, chunk_seq=2),
    "AIRSPEED": dict(id=1, airspeed=21.75, temperature=1875, raw_press=2.875, flags=1),
    "GLOBAL_POSITION_SENSOR": dict(target_system=1, target_component=1, id=3,
                                   time_usec=1700000000500000, processing_time=25000, source=2,
                                   flags=5, lat=473977420, lon=85455940, alt_ellipsoid=535.5,
                                   alt=488.25, eph=2.5, epv=4.75),
    "ODOMETRY": dict(time_usec=1700000001000000, frame_id=20, child_frame_id=12, x=1.5, y=-2.5,
                     z=-30.25, q=[0.5, -0.5, 0.5, -0.5], vx=20.5, vy=-0.75, vz=0.125,
                     rollspeed=0.0625, pitchspeed=-0.03125, yawspeed=0.015625,
                     pose_covariance=[1 + i / 4 for i in range(21)],
                     velocity_covariance=[-1 - i / 16 for i in range(21)], reset_counter=3,
                     estimator_type=6, quality=-1),
}


def truncated_values(message):
    """FULL with the extensions and the last field of the wire order zeroed: a shorter frame."""
    values = dict(FULL[message.name])
    base = [f for f in message.wire if not f.extension]
    for f in message.fields:
        if f.extension or f is base[-1]:
            values.pop(f.name, None)
    return values


def cases(messages):
    """(label, message, values, header) of every golden frame."""
    out = []
    for i, name in enumerate(WANTED):
        m = messages[name]
        out.append((f"{name} full", m, FULL[name], (i + 1, 42, 191)))
        out.append((f"{name} truncated", m, truncated_values(m), (200 + i, 1, 1)))
    out.append(("ATTITUDE all zero", messages["ATTITUDE"], {}, (0, 255, 0)))
    return out


def cpp_literal(field, value):
    if field.type == "char":
        return f'Chars<{field.count}>("{value}")'
    if field.count is not None:
        return "{" + ", ".join(scalar(field, v) for v in value) + "}"
    return scalar(field, value)


def scalar(field, value):
    if field.type in ("float", "double"):
        text = repr(float(value))
        return text + ("f" if field.type == "float" else "")
    if field.type in ("uint64_t",):
        return f"{value}ULL"
    if field.type in ("int64_t",):
        return f"{value}LL"
    if field.type == "uint32_t":
        return f"{value}U"
    return str(value)


def camel(name):
    return "".join(part.capitalize() for part in name.split("_"))


def hex_lines(data, indent, tail):
    """The hex of data as adjacent C++ string literals of at most 88 digits."""
    text = data.hex()
    chunks = [text[i:i + 88] for i in range(0, len(text), 88)]
    out = [f'{indent}"{c}"' for c in chunks]
    out[-1] += tail
    return out


def emit_cpp(messages):
    lines = ["// clang-format off",
             "// BEGIN generated by scripts/mavlink_golden.py --cpp (do not edit by hand)",
             "// {id, name, CRC_EXTRA, min_length, max_length} of every known message.",
             "const ExpectedInfo kExpectedInfo[] = {"]
    for name in WANTED:
        m = messages[name]
        lines.append(f'    {{{m.id}, "{m.name}", {m.crc_extra}, {m.min_length}, {m.max_length}}},')
    lines.append("};")
    lines.append("")
    lines.append("// {label, message (fields in XML order), header {seq, sysid, compid}, frame hex}.")
    lines.append("const GoldenFrame kGoldenFrames[] = {")
    for label, m, values, (seq, sysid, compid) in cases(messages):
        inits = [f".{f.name} = {cpp_literal(f, values[f.name])}" for f in m.fields
                 if f.name in values]
        frame = frame_v2(m, payload(m, values), seq, sysid, compid)
        text = f'{{"{label}", {camel(m.name)}{{{", ".join(inits)}}}, {{{seq}, {sysid}, {compid}}},'
        # Break lines only after the commas between fields (\x00 holds the other spaces).
        text = text.replace(" = ", "\x00=\x00")
        text = re.sub(r'"[^"]*"', lambda q: q.group(0).replace(" ", "\x00"), text)
        lines += [line.replace("\x00", " ") for line in
                  textwrap.wrap(text, 100, initial_indent="    ", subsequent_indent="     ",
                                break_long_words=False, break_on_hyphens=False)]
        lines += hex_lines(frame, "     ", "},")
    lines.append("};")
    lines.append("")
    hb, att = messages["HEARTBEAT"], messages["ATTITUDE"]
    v1 = frame_v1(hb, payload(hb, FULL["HEARTBEAT"]), 9, 7, 1)
    lines.append("// HEARTBEAT full as a MAVLink 1 frame, header {9, 7, 1}.")
    lines.append("const char kHeartbeatV1Hex[] =")
    lines += hex_lines(v1, "    ", ";")
    signature = bytes([5]) + (0x0000123456789A).to_bytes(6, "little") + bytes(range(0xA1, 0xA7))
    signed = frame_v2(att, payload(att, FULL["ATTITUDE"]), 17, 3, 4, incompat=1,
                      signature=signature)
    lines.append("// ATTITUDE full signed (incompat_flags 0x01, link 5), header {17, 3, 4}.")
    lines.append("const char kAttitudeSignedHex[] =")
    lines += hex_lines(signed, "    ", ";")
    lines.append("// END generated by scripts/mavlink_golden.py --cpp")
    lines.append("// clang-format on")
    return "\n".join(lines)


def write_corpus(messages, folder):
    os.makedirs(folder, exist_ok=True)
    stream = b""
    for label, m, values, (seq, sysid, compid) in cases(messages):
        stream += frame_v2(m, payload(m, values), seq, sysid, compid)
    hb, att = messages["HEARTBEAT"], messages["ATTITUDE"]
    v1 = frame_v1(hb, payload(hb, FULL["HEARTBEAT"]), 9, 7, 1)
    signed = frame_v2(att, payload(att, FULL["ATTITUDE"]), 17, 3, 4, incompat=1,
                      signature=bytes(13))
    odo = frame_v2(messages["ODOMETRY"], payload(messages["ODOMETRY"], FULL["ODOMETRY"]), 1, 1, 1)
    corrupt = bytearray(odo)
    corrupt[40] ^= 0x10
    seeds = {
        "all_messages.bin": stream,
        "heartbeat_v1.bin": v1,
        "attitude_signed.bin": signed,
        "garbage_then_frames.bin": b"\x00\xfd\x01\xfe\x55" + v1 + signed,
        "corrupt_then_good.bin": bytes(corrupt[:100]) + odo,
    }
    for name, data in seeds.items():
        with open(os.path.join(folder, name), "wb") as f:
            f.write(data)


def main(argv):
    here = os.path.dirname(os.path.abspath(__file__))
    spec = os.path.join(here, "..", "..", "shared", "spec", "mavlink")
    if "--spec" in argv:
        spec = argv[argv.index("--spec") + 1]
    messages = load(spec)
    missing = [n for n in WANTED if n not in messages]
    if missing:
        print("mavlink_golden: not in the XML:", ", ".join(missing), file=sys.stderr)
        return 1
    if "--cpp" in argv:
        print(emit_cpp(messages))
    elif "--corpus" in argv:
        write_corpus(messages, argv[argv.index("--corpus") + 1])
    else:
        print(f"{'id':>4} {'name':<26} {'crc_extra':>9} {'min':>4} {'max':>4}")
        for name in WANTED:
            m = messages[name]
            print(f"{m.id:>4} {m.name:<26} {m.crc_extra:>9} {m.min_length:>4} {m.max_length:>4}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
