# SPDX-License-Identifier: Apache-2.0
"""The C chunk record scan (bag/_mcapc.c) equals its Python twin (reader.py
``_chunk_messages_python``) on every chunk of real bags: the same rows (same types, the same
topic, type and schema objects), the same result, the same exception with the same message,
the same registry state; with topic subsets (unwanted channels), bad channels, unknown
channels (``known``), the registry of a sequential read, bytearray and memoryview input, and
on thousands of damaged chunks (every truncation, opcodes and lengths rewritten, random byte
flips). ``read_bag_raw`` reads the same with either scan, with and without summary."""

from __future__ import annotations

import copy
import random
import struct
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from spacecraft_fdi import native as switch
from spacecraft_fdi.bag import BagWriter, read_bag_raw, reader
from spacecraft_fdi.bag.reader import ReadIssue, mcap_native_available

pytestmark = pytest.mark.skipif(not mcap_native_available(),
                                reason="the C extension _mcapc is not built")

PATH = Path("fuzz.mcap")
OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_DATA_END = 0x03, 0x04, 0x05, 0x06, 0x0F
Scan = Callable[..., bool]
PY: Scan = reader._chunk_messages_python
C: Scan = reader._chunk_messages          # the C scan under the default engine (auto)


# -- bags --------------------------------------------------------------------------------------

def _sensor_rows(n: int = 40) -> list[tuple[str, Any, int]]:
    from sensor_msgs.msg import JointState

    from spacecraft_fdi.ros.convert import sample_to_msg

    rows = []
    for k in range(n):
        ns = 1_000_000_000 + k * 100_000_000
        vals = (0.01 * k, -0.02, 3.0)
        rows.append(("/gyro", sample_to_msg("gyro", 0.0, vals, stamp_ns=ns,
                                            frame_id="body" if k % 2 else None), ns))
        rows.append(("/uv_sensor", sample_to_msg("uv_sensor", 0.0, vals[:2], stamp_ns=ns), ns))
        rows.append(("/torque_cmd", sample_to_msg("torque_cmd", 0.0, vals, stamp_ns=ns),
                     ns if k % 7 else ns - 250_000_000))   # log times out of order
        j = JointState()
        j.header.stamp.sec, j.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        j.name, j.velocity = ["wheel1", "wheel2", "wheel3"][:1 + k % 3], [1.0 * k] * (1 + k % 3)
        rows.append(("/wheels", j, ns))
    return rows


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Bags of our writer (zstd, lz4, none; small chunks), a simulator bag, a bag of the mcap
    library with a json channel and a schema-less one (bad), and a cut (summary-less) bag."""
    from mcap.writer import Writer

    from spacecraft_fdi.ros.simbag import write_sim_bag
    from spacecraft_fdi.sim import Simulator, load_scenario, load_sim_config

    d = tmp_path_factory.mktemp("mcap_native")
    out: dict[str, Path] = {}
    rows = _sensor_rows()
    for compression in ("zstd", "lz4", "none"):
        p = out[compression] = d / f"{compression}.mcap"
        with BagWriter(p, compression=compression, chunk_size=1500) as bag:
            for topic, msg, ns in rows:
                bag.write(topic, msg, ns)
    out["sim"] = d / "sim.mcap"
    write_sim_bag(out["sim"], Simulator(load_sim_config(), load_scenario("case3"),
                                        duration=4.0))
    p = out["mixed"] = d / "mixed.mcap"
    with open(p, "wb") as f:
        w = Writer(f, chunk_size=600)
        w.start(profile="ros2", library="test")
        s1 = w.register_schema(name="pkg/msg/A", encoding="ros2msg", data=b"float64 x")
        s2 = w.register_schema(name="pkg/msg/B", encoding="ros2msg", data=b"string s")
        js = w.register_schema(name="x", encoding="jsonschema", data=b"{}")
        a = w.register_channel(topic="/a", message_encoding="cdr", schema_id=s1)
        b = w.register_channel(topic="/b", message_encoding="cdr", schema_id=s2)
        j = w.register_channel(topic="/json", message_encoding="json", schema_id=js)
        n = w.register_channel(topic="/noschema", message_encoding="cdr", schema_id=0)
        for k in range(60):
            w.add_message(a, log_time=10 * k, data=bytes(range(k % 30)), publish_time=k,
                          sequence=k)
            w.add_message(b, log_time=10 * k + 1, data=b"\x00\x01\x00\x00" + bytes(k % 5),
                          publish_time=k)
            if k == 40:
                w.add_message(j, log_time=10 * k + 2, data=b"{}", publish_time=k)
            if k == 50:
                w.add_message(n, log_time=10 * k + 3, data=b"", publish_time=k)
        w.finish()
    data = out["zstd"].read_bytes()
    p = out["cut"] = d / "cut.mcap"
    p.write_bytes(data[:len(data) * 2 // 3])   # no summary: read sequentially
    return out


def _chunks(path: Path) -> list[bytes]:
    """The decompressed records of every chunk of a file, in file order."""
    data = path.read_bytes()
    out, pos = [], 8
    while pos + 9 <= len(data):
        op = data[pos]
        end = pos + 9 + struct.unpack_from("<Q", data, pos + 1)[0]
        if end > len(data) or op == OP_DATA_END:
            break
        if op == OP_CHUNK:
            body = data[pos + 9:end]
            _t0, _t1, size, crc = struct.unpack_from("<QQQI", body, 0)
            kind, p = reader._string(body, 28)
            rlen = struct.unpack_from("<Q", body, p)[0]
            out.append(reader._decompress(path, pos, kind, body[p + 8:p + 8 + rlen], size, crc,
                                          True))
        pos = end
    return out


def _tables(path: Path, topics: frozenset[str] | None = None
            ) -> tuple[dict[int, tuple[str, str, bytes]], dict[int, tuple[Any, Any]], set[int]]:
    """``wanted``, ``bad``, ``known`` of a file with summary, as ``_fast_rows`` builds them."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    wanted, bad = reader._channel_tables(summary, topics)
    return wanted, bad, set(summary.channels)


def _records(recs: bytes) -> Iterator[tuple[int, int, int]]:
    """``(offset, opcode, length)`` of each whole record of a chunk."""
    pos = 0
    while pos + 9 <= len(recs):
        op, n = recs[pos], struct.unpack_from("<Q", recs, pos + 1)[0]
        yield pos, op, n
        pos += 9 + n


# -- comparing ---------------------------------------------------------------------------------

def _run(scan: Scan, recs: Any, wanted: dict, bad: dict, known: Any, rows: list,
         registry: Any) -> tuple[Any, ...]:
    try:
        return ("ok", scan(PATH, recs, wanted, bad, known, rows, registry))
    except Exception as exc:  # noqa: BLE001 - compared
        return ("raise", type(exc), str(exc))


def _same_rows(got: list, want: list) -> None:
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        assert type(g) is tuple and len(g) == 5
        assert type(g[0]) is int and g[0] == w[0]
        assert g[1] is w[1] and g[2] is w[2] and g[4] is w[4]   # the wanted entry's objects
        assert type(g[3]) is type(w[3]) and g[3] == w[3]


def _compare(recs: Any, wanted: dict, bad: dict, known: Any = None, *,
             registry: reader._Registry | None = None, rows: list | None = None) -> tuple:
    """Run both scans on the same input (each on its own copy of rows and registry) and
    assert the same outcome; return it."""
    before = list(rows or [])
    rows_py, rows_c = list(before), list(before)
    if registry is not None:
        reg_py, reg_c = copy.deepcopy(registry), copy.deepcopy(registry)
        want = _run(PY, recs, reg_py.wanted, reg_py.bad, known, rows_py, reg_py)
        got = _run(C, recs, reg_c.wanted, reg_c.bad, known, rows_c, reg_c)
        assert (reg_c.schemas, reg_c.wanted, reg_c.bad) == \
            (reg_py.schemas, reg_py.wanted, reg_py.bad)
    else:
        want = _run(PY, recs, wanted, bad, known, rows_py, None)
        got = _run(C, recs, wanted, bad, known, rows_c, None)
    assert got == want
    if registry is None:
        _same_rows(rows_c, rows_py)
    else:   # the objects are the registry copy's
        assert rows_c == rows_py and [type(r[3]) for r in rows_c] == [type(r[3]) for r in rows_py]
    return want


# -- real bags ---------------------------------------------------------------------------------

def test_the_reader_uses_the_c_scan_unless_switched_off(monkeypatch) -> None:
    assert switch.kernel("mcap") is switch.built("mcap") is not None
    seen: list[int] = []
    real = reader._chunk_messages_python

    def spy(*args: object) -> bool:
        seen.append(1)
        return real(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(reader, "_chunk_messages_python", spy)
    with switch.use("python"):
        reader._chunk_messages(PATH, b"", {}, {}, None, [], None)
    assert seen == [1]


@pytest.mark.parametrize("name", ["zstd", "lz4", "none", "sim"])
def test_every_chunk_gives_the_same_rows(bags, name) -> None:
    path = bags[name]
    chunks = _chunks(path)
    assert len(chunks) > (0 if name == "sim" else 5)
    for topics in (None, frozenset({"/gyro", "/wheels"}), frozenset({"/nothing"})):
        wanted, bad, known = _tables(path, topics)
        assert not bad
        rows: list = []
        for recs in chunks:
            assert _compare(recs, wanted, bad, known, rows=rows) == ("ok", True)
            PY(PATH, recs, wanted, bad, known, rows, None)
        if name != "sim":
            assert len(rows) == {None: 160, frozenset({"/nothing"}): 0}.get(topics, 80)


def test_input_types_give_the_python_results(bags) -> None:
    """bytearray and memoryview rows hold bytearray and memoryview slices, as in Python;
    other arguments (a list as known, a dict subclass, a memoryview of another format) are
    the Python loop's entirely."""
    path = bags["none"]
    wanted, bad, known = _tables(path)
    recs = _chunks(path)[0]
    for buf in (recs, bytearray(recs), memoryview(recs), memoryview(bytearray(recs))[3:]):
        _compare(buf, wanted, bad, known)
        _compare(buf, wanted, bad, None)
    rows: list = []
    scan = switch.built("mcap").chunk_messages
    assert scan(memoryview(recs), wanted, bad, known, rows, None) is True
    assert type(rows[0][3]) is memoryview
    odd = [(recs, wanted, bad, sorted(known)), (recs, type("D", (dict,), {})(wanted), bad, known),
           (memoryview(recs).cast("c"), wanted, bad, known)]
    for buf, w, b, k in odd:
        assert switch.built("mcap").chunk_messages(buf, w, b, k, [], None) == 0
        _compare(buf, w, b, k)
    released = memoryview(recs)
    released.release()
    assert _compare(released, wanted, bad, known)[1] is ValueError


def test_odd_wanted_entries_give_the_python_results(bags) -> None:
    """None (not wanted), a list, a short tuple (IndexError), a longer tuple (its first
    three items) as a wanted entry."""
    path = bags["none"]
    wanted, bad, known = _tables(path)
    recs = _chunks(path)[0]
    cids = sorted(wanted)
    for odd in (None, list(wanted[cids[0]]), wanted[cids[0]][:2], (*wanted[cids[0]], "x")):
        for cid in cids[:2]:
            w = {**wanted, cid: odd}
            for k in (None, known, known - {cid}):
                _compare(recs, w, bad, k)
                _compare(recs, w, {cid: (None, None)}, k)   # not a BagError: AttributeError


def test_unknown_channels_stop_the_scan_with_the_rows_before(bags) -> None:
    path = bags["zstd"]
    wanted, bad, known = _tables(path)
    chunks = _chunks(path)
    for cid in known:
        # a wanted channel is not looked up in known
        assert {_compare(recs, wanted, bad, known - {cid}) for recs in chunks} == {("ok", True)}
        others = {c: v for c, v in wanted.items() if c != cid}
        assert ("ok", False) in [_compare(recs, others, bad, known - {cid}) for recs in chunks]


def test_bad_channels_raise_the_same_error_after_the_same_rows(bags) -> None:
    path = bags["mixed"]
    chunks = _chunks(path)
    seen = set()
    for topics in (None, frozenset({"/a", "/json"}), frozenset({"/noschema", "/b"}),
                   frozenset({"/a"})):
        wanted, bad, known = _tables(path, topics)
        rows: list = []
        for recs in chunks:
            out = _compare(recs, wanted, bad, known, rows=rows)
            if out[0] == "raise":
                assert out[1] is reader.BagError
                seen.add(out[2])
            try:
                PY(PATH, recs, wanted, bad, known, rows, None)
            except reader.BagError:
                pass
    assert seen == {f"{PATH}: topic '/json' has message encoding 'json', not cdr (not a ROS 2 "
                    "bag?)", f"{PATH}: topic '/noschema' has no schema (message type unknown)"}


@pytest.mark.parametrize("name", ["zstd", "mixed", "cut", "lz4"])
def test_sequential_reading_fills_the_same_registry(bags, name) -> None:
    path = bags[name]
    chunks = _chunks(path)
    for topics in (None, frozenset({"/gyro", "/b", "/json"})):
        reg = reader._Registry(PATH, topics)
        rows: list = []
        for recs in chunks:
            out = _compare(recs, reg.wanted, reg.bad, None, registry=reg, rows=rows)
            try:
                PY(PATH, recs, reg.wanted, reg.bad, None, rows, reg)
            except reader.BagError:
                assert out[0] == "raise"
                break
        assert reg.wanted


@pytest.mark.parametrize("name", ["zstd", "lz4", "none", "mixed", "cut", "sim"])
def test_read_bag_raw_is_the_same_with_either_scan(bags, name, monkeypatch) -> None:
    def read(scan: Scan) -> tuple:
        monkeypatch.setattr(reader, "_chunk_messages", scan)
        issues: list[ReadIssue] = []
        try:
            got: Any = [tuple(m) for m in read_bag_raw(bags[name], issues=issues)]
        except reader.BagError as exc:
            got = str(exc)
        return got, issues

    assert read(C) == read(PY)


# -- damaged chunks ----------------------------------------------------------------------------

def _configs(path: Path) -> list[tuple[dict, dict, Any, reader._Registry | None]]:
    """(wanted, bad, known, registry) to scan a damaged chunk with."""
    wanted, bad, known = _tables(path)
    some = {c: v for i, (c, v) in enumerate(sorted(wanted.items())) if i % 2}
    return [(wanted, bad, None, None), (wanted, bad, known, None),
            (some, bad, known - {min(known)}, None), (wanted, {}, known, None),
            ({}, {}, None, reader._Registry(PATH, None))]


def _mutations(recs: bytes, rng: random.Random, n_random: int) -> Iterator[bytes]:
    for k in range(len(recs) + 1):          # every truncation
        yield recs[:k]
    for pos, op, n in _records(recs):
        head = recs[:pos]
        for new_op in (0x00, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, 0xFF):
            if new_op != op:
                yield head + bytes([new_op]) + recs[pos + 1:]
        left = len(recs) - pos - 9
        for new_n in (0, 1, 2, 8, 21, 22, 23, n - 1, n + 1, left, left + 1, left - 1,
                      2**63, 2**64 - 1, 2**64 - pos - 9, 2**64 - pos - 8):
            if 0 <= new_n < 2**64 and new_n != n:
                yield head + bytes([op]) + struct.pack("<Q", new_n) + recs[pos + 9:]
        for b in range(1, 9):               # each length byte
            yield recs[:pos + b] + bytes([recs[pos + b] ^ 0xFF]) + recs[pos + b + 1:]
        if op == OP_MESSAGE and n >= 2:     # other channel ids
            for cid in (0, 1, 2, 3, 4, 7, 0xFFFF):
                yield recs[:pos + 9] + struct.pack("<H", cid) + recs[pos + 11:]
    for _ in range(n_random):               # random byte flips
        buf = bytearray(recs)
        for _ in range(rng.randint(1, 4)):
            buf[rng.randrange(len(buf))] = rng.randrange(256)
        yield bytes(buf)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["none", "mixed"])
def test_damaged_chunks_give_the_same_results_and_errors(bags, name) -> None:
    rng = random.Random(20240516)
    path = bags[name]
    chunks = _chunks(path)
    configs = _configs(path)
    outcomes: dict[Any, int] = {}
    n = 0
    for recs in (chunks[0], chunks[len(chunks) // 2]):
        for buf in _mutations(recs, rng, 1500):
            for wanted, bad, known, registry in configs:
                out = _compare(buf, wanted, bad, known, registry=registry)
                key = out if out[0] == "ok" else out[1]
                outcomes[key] = outcomes.get(key, 0) + 1
                n += 1
            if n % 7 == 0:
                _compare(bytearray(buf), *configs[1][:3])
                _compare(memoryview(buf), *configs[1][:3])
    assert n > 10_000
    # the fuzz reaches every outcome: done, stopped, struct.error, BagError (bad channels)
    assert {("ok", True), ("ok", False), struct.error} <= set(outcomes)
    if name == "mixed":
        assert reader.BagError in outcomes


def test_the_c_scan_hands_over_at_the_record_it_leaves(bags) -> None:
    """A header cut short, a bad channel: the C scan returns the record's offset with the rows
    before it appended; the Python loop goes on from there."""
    path = bags["mixed"]
    wanted, bad, known = _tables(path)
    recs = _chunks(path)[0]
    messages = [pos for pos, op, _n in _records(recs) if op == OP_MESSAGE]
    last = messages[-1]
    rows: list = []
    scan = switch.built("mcap").chunk_messages
    assert scan(recs[:last + 20], wanted, bad, known, rows, None) == last
    ref: list = []
    assert PY(PATH, recs[:last], wanted, bad, known, ref, None) is True
    assert rows == ref and len(rows) == len(messages) - 1
    with pytest.raises(struct.error):
        C(PATH, recs[:last + 20], wanted, bad, known, [], None)
    cut = recs[:len(recs) - 3]   # the last record's length runs past the end: False
    assert switch.built("mcap").chunk_messages(cut, wanted, bad, known, [], None) is False
