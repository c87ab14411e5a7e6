# SPDX-License-Identifier: Apache-2.0
"""The C raw-CDR decoders (bag/_cdrc.c) equal their Python twins (bag/cdr.py
``decode_*_python``): on encoder output, on thousands of damaged buffers (same values, same
types, ``None`` in the same cases), on bytearray and memoryview input; bad types refused."""

from __future__ import annotations

import math
import random
import struct
from collections.abc import Callable, Iterator
from typing import Any

import pytest

from spacecraft_fdi import native as switch
from spacecraft_fdi.bag import cdr
from spacecraft_fdi.bag.cdr import native_available

pytestmark = pytest.mark.skipif(not native_available(),
                                reason="the C extension _cdrc is not built")

NAMES = ("decode_header", "decode_vector3_stamped", "decode_imu_angular_velocity",
         "decode_joint_state")
FRAMES = ("", "b", "body", "abcdefg", "base_link_long", "ωμέγα", "日本語フレーム", "😀", "é" * 5)
JOINTS = ((), ("",), ("wheel1",), ("wheel1", "wheel2", "wheel3"), ("é", "ab", "wheel_λ", "x"),
          ("😀" * 3,))
SPECIAL = (0.0, -0.0, 1.5, -2.25e-3, math.inf, -math.inf, math.nan, 5e-324, 1e308)


PAIRS: list[tuple[str, Callable[[Any], Any], Callable[[Any], Any]]] = [
    (n, getattr(switch.built("cdr"), n), getattr(cdr, n + "_python")) for n in NAMES
] if native_available() else []
"""(name, C decoder, Python twin)."""


def _same(a: Any, b: Any) -> bool:
    """Equal values of the same types, floats bit for bit (NaN payloads, -0.0)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        return struct.pack("<d", a) == struct.pack("<d", b)
    return bool(a == b)


def _check(buf: bytes, expect: dict[str, Any] | None = None) -> dict[str, Any]:
    """Each C decoder's result on ``buf`` is its Python twin's; the results by name."""
    out = {}
    for name, native, python in PAIRS:
        want = python(buf)
        got = native(buf)
        assert _same(got, want), (name, buf.hex(), got, want)
        out[name] = got
    if expect is not None:
        for name, want in expect.items():
            assert _same(out[name], want), (name, out[name], want)
    return out


def _values(rng: random.Random, n: int) -> tuple[float, ...]:
    return tuple(rng.choice(SPECIAL) if rng.random() < 0.3 else rng.uniform(-1e3, 1e3)
                 for _ in range(n))


def _valid() -> Iterator[tuple[str, bytes]]:
    """(decoder name, encoder output) of the three types over frames, name lists and
    sequence lengths."""
    rng = random.Random(7)
    for i, frame in enumerate(FRAMES):
        sec = (-(2 ** 31), -1, 0, 1, 2 ** 31 - 1)[i % 5]
        nsec = (0, 1, 999_999_999, 2 ** 32 - 1)[i % 4]
        yield NAMES[1], cdr.encode_vector3_stamped(sec, nsec, frame, *_values(rng, 3))
        yield NAMES[2], cdr.encode_imu(sec, nsec, frame, _values(rng, 4), _values(rng, 9),
                                       _values(rng, 3), _values(rng, 9), _values(rng, 3),
                                       _values(rng, 9))
        for names in JOINTS:
            for lens in ((0, 0, 0), (len(names),) * 3, (0, len(names), 0), (1, 0, 3),
                         (5, 2, 0)):
                yield NAMES[3], cdr.encode_joint_state(sec, nsec, frame, names,
                                                       *(_values(rng, n) for n in lens))


def test_public_decoders_are_the_native_ones():
    for name in NAMES:
        assert getattr(cdr, name) is getattr(switch.built("cdr"), name)
        assert callable(getattr(cdr, name + "_python"))


def test_native_equals_python_on_encoder_output():
    seen = 0
    for kind, buf in _valid():
        out = _check(buf)
        assert out["decode_header"] is not None and out[kind] is not None, (kind, buf.hex())
        seen += 1
    assert seen > 250
    # the values, not only the twins' agreement
    rng = random.Random(3)
    pos, vel, eff = _values(rng, 2), (), _values(rng, 1)
    buf = cdr.encode_joint_state(-5, 7, "ωμέγα", ("a", "é"), pos, vel, eff)
    _check(buf, {"decode_header": (-5, 7, "ωμέγα", 16 + len("ωμέγα".encode()) + 1),
                 "decode_joint_state": (-5, 7, ("a", "é"), pos, vel, eff)})
    buf = cdr.encode_vector3_stamped(1, 500, "body", 0.1, 0.2, math.nan)
    _check(buf, {"decode_vector3_stamped": (1, 500, 0.1, 0.2, math.nan)})
    w = (1.0, -math.inf, 5e-324)
    buf = cdr.encode_imu(2 ** 31 - 1, 2 ** 32 - 1, "", (0, 0, 0, 1), (0,) * 9, w, (0,) * 9,
                         (0, 0, 9.81), (0,) * 9)
    _check(buf, {"decode_imu_angular_velocity": (2 ** 31 - 1, 2 ** 32 - 1, *w)})


def _u32_values(buf: bytes, pos: int) -> set[int]:
    v = struct.unpack_from("<I", buf, pos)[0]
    rest = len(buf) - pos
    cand = {0, 1, 2, 3, 4, 5, 7, 8, 9, v - 1, v + 1, v + 4, v + 8, 2 * v, rest - 4, rest - 5,
            rest, len(buf), 2 ** 31 - 1, 2 ** 31, 2 ** 32 - 1}
    return {x for x in cand if 0 <= x < 2 ** 32 and x != v}


def _mutations(buf: bytes, rng: random.Random) -> Iterator[bytes]:
    n = len(buf)
    for k in range(n):                       # truncation at every length
        yield buf[:k]
    for tail in (b"\x00", b"\x00" * 4, b"\x00" * 8, b"\xff", buf[-8:]):
        yield buf + tail
    for i in range(n):                       # one byte changed, everywhere
        for v in {0x00, 0xFF, 0x80, 0xC0, 0xED, buf[i] ^ 0x01, buf[i] ^ 0x80} - {buf[i]}:
            yield buf[:i] + bytes([v]) + buf[i + 1:]
    for pos in range(0, n - 3):              # length / count fields (and the rest) rewritten
        if pos % 4 == 0 or rng.random() < 0.1:
            for v in _u32_values(buf, pos):
                yield buf[:pos] + struct.pack("<I", v) + buf[pos + 4:]
    for _ in range(300):                     # seeded random edits, one to four at a time
        b = bytearray(buf)
        for _ in range(rng.randint(1, 4)):
            op = rng.randrange(4)
            i = rng.randrange(len(b) + 1)
            if op == 0 and i < len(b):
                b[i] = rng.randrange(256)
            elif op == 1:
                b[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 9)))
            elif op == 2:
                del b[i:i + rng.randint(1, 9)]
            else:
                b[i:i] = b[i:i + rng.randint(1, 16)]
        yield bytes(b)


def _with_strings(buf: bytes, placeholder: bytes, raw: bytes) -> bytes:
    """``buf`` with its (first) string of ``placeholder`` bytes replaced by ``raw`` (same
    length): bytes no encoder writes (bad UTF-8, NUL inside, a missing terminator)."""
    i = buf.index(placeholder + b"\x00")
    return buf[:i] + raw + buf[i + len(raw):]


BAD_TEXT = (b"\xff", b"\x80", b"\xc0\xaf", b"\xed\xa0\x80", b"\xf4\x90\x80\x80", b"\xe2\x82",
            b"a\x00b", b"\x00", b"ab\x00", b"\xc3\xa9", b"\xf0\x9f\x98\x80", b"\xef\xbb\xbf",
            b"\xf8\x88\x80\x80\x80", b"\xe0\x80\x80")


def _crafted() -> Iterator[bytes]:
    for raw in BAD_TEXT:
        k = len(raw)
        v3 = cdr.encode_vector3_stamped(1, 2, "F" * k, 1.0, 2.0, 3.0)
        imu = cdr.encode_imu(1, 2, "F" * k, (0,) * 4, (0,) * 9, (1, 2, 3), (0,) * 9, (0,) * 3,
                             (0,) * 9)
        js = cdr.encode_joint_state(1, 2, "fr", ("ok", "Q" * k), (1.0,), (2.0, 3.0), ())
        yield _with_strings(v3, b"F" * k, raw)
        yield _with_strings(imu, b"F" * k, raw)
        yield _with_strings(js, b"Q" * k, raw)
        # the terminator overwritten too: the string runs into the next field
        yield _with_strings(v3, b"F" * k, raw[:-1] + b"Z" + b"\x01")[:-1] + b"\x00"
        yield _with_strings(js, b"Q" * k, raw + b"Z")


@pytest.mark.slow
def test_native_equals_python_on_damaged_buffers():
    rng = random.Random(2024)
    bases = [buf for _kind, buf in _valid()]
    rng.shuffle(bases)
    bases = bases[:40] + [b for b in bases if len(b) < 60][:10]
    found = dict.fromkeys(NAMES, 0)
    total = 0
    for buf in [*bases, *_crafted()]:
        for m in [buf, *_mutations(buf, rng)]:
            out = _check(m)
            total += 1
            for name, r in out.items():
                found[name] += r is not None
            if rng.random() < 0.05:          # other buffer types, the same answers
                want = [out[n] for n in NAMES]
                big = b"\x01\x02\x03" + m + b"\x04"
                for view in (bytearray(m), memoryview(m), memoryview(bytearray(m)),
                             memoryview(big)[3:-1]):
                    assert all(_same(f(view), w) for (_n, f, _p), w in zip(PAIRS, want))
                assert all(_same(p(bytearray(m)), w) for (_n, _f, p), w in zip(PAIRS, want))
    assert total > 20_000
    # damaged buffers that still decode (changed values, other lengths...) were met too
    assert all(v > 500 for v in found.values()), found


REPEATED = (("wheel1", "wheel1"), ("wheel1", "wheel2", "wheel1"), ("a", "b", "c", "c"),
            ("", ""), ("é", "é", "é"))


def test_repeated_joint_names_are_refused_by_both_twins():
    """A JointState that names a joint twice decodes to ``None`` in C and in Python
    (issue 23: which velocity is the joint's is unknown), damaged variants agree, and the
    Python memo never keeps such a names section."""
    rng = random.Random(23)
    for names in REPEATED:
        for frame in ("", "body"):
            buf = cdr.encode_joint_state(1, 2, frame, names, (), (1.0,) * len(names), ())
            assert _check(buf)["decode_joint_state"] is None
            cdr._JOINT_NAMES = None
            assert cdr.decode_joint_state_python(buf) is None and cdr._JOINT_NAMES is None
            for m in _mutations(buf, rng):
                _check(m)
    # distinct names that share a prefix or differ only in one byte still decode
    buf = cdr.encode_joint_state(1, 2, "f", ("w1", "w11", "w2"), (), (1.0, 2.0, 3.0), ())
    assert _check(buf)["decode_joint_state"][2] == ("w1", "w11", "w2")
    # a names memo of ("a", "b") does not make ("a", "a") decode
    cdr.decode_joint_state_python(cdr.encode_joint_state(1, 2, "f", ("a", "b"), (), (), ()))
    assert cdr.decode_joint_state_python(
        cdr.encode_joint_state(1, 2, "f", ("a", "a"), (), (), ())) is None


def test_crafted_strings_are_refused_as_in_python():
    for buf in _crafted():
        _check(buf)
    # a valid multi-byte frame and name decode, invalid ones give None
    v3 = cdr.encode_vector3_stamped(1, 2, "FFF", 1.0, 2.0, 3.0)
    assert _check(_with_strings(v3, b"FFF", b"\xed\xa0\x80"))["decode_header"] is None
    assert _check(_with_strings(v3, b"FFF", b"a\x00b"))["decode_vector3_stamped"] is None
    assert _check(_with_strings(v3, b"FFF", "é".encode() + b"x"))["decode_header"][2] == "éx"
    js = cdr.encode_joint_state(1, 2, "fr", ("Q",), (), (1.0,), ())
    assert _check(_with_strings(js, b"Q", b"\xff"))["decode_joint_state"] is None


def test_python_joint_names_memo_unaffected_by_native_calls():
    """The Python twin's names memo stays exact when native and Python decodes interleave
    (the C decoder neither reads nor writes it)."""
    native = switch.built("cdr").decode_joint_state
    py = cdr.decode_joint_state_python
    cases = [("f", ("wheel1", "wheel2", "wheel3")), ("frame_long", ("wheel1", "wheel2")),
             ("", ("wheel1", "wheel2", "wheel3")), ("é", ("wheel1", "x"))]
    for frame, names in cases * 2:
        data = cdr.encode_joint_state(1, 2, frame, names, (), tuple(range(len(names))), ())
        for buf in (data, data[:-1], data[:-8], data + b"\x00" * 8):
            memo = cdr._JOINT_NAMES
            got = native(buf)
            assert cdr._JOINT_NAMES is memo
            warm = py(buf)
            cdr._JOINT_NAMES = None
            cold = py(buf)
            assert _same(warm, cold) and _same(got, cold), (frame, names, len(buf))


def test_bad_types():
    for name, native, python in PAIRS:
        for bad in (None, 5, 1.5, object()):
            with pytest.raises(TypeError):
                python(bad)
            with pytest.raises(TypeError):
                native(bad)
        # what the Python code answers for objects that are not bytes: None (their [:4] is not
        # the encapsulation header, or they are shorter than a header)
        for other in ("x" * 40, "", [0, 1, 0, 0] * 10, ("a",)):
            assert python(other) is None and native(other) is None, (name, other)
        # a buffer that is not C-contiguous: not decoded
        good = cdr.encode_vector3_stamped(1, 2, "body", 1.0, 2.0, 3.0)
        strided = memoryview(bytes(b for x in good for b in (x, x)))[::2]
        assert bytes(strided) == good
        with pytest.raises(TypeError):
            native(strided)
        assert native(memoryview(bytes(40))[::2]) is None   # no header: None, as in Python
        with pytest.raises(TypeError):
            native()            # type: ignore[call-arg]
