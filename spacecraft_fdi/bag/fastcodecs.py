# SPDX-License-Identifier: Apache-2.0
"""The built-in fast raw-CDR codecs (``bag/codecs.py``): Imu, Vector3Stamped, JointState.

Built on :mod:`spacecraft_fdi.bag.cdr` (fixed layouts, optional C decoders ``_cdrc``): the
Imu's angular velocity, a Vector3Stamped's vector, a JointState's velocities by joint name.
Each serves a stream only when its channels are exactly such fields and the bag's schema
(decoding) or the installed layout (encoding) is the one the layout was written for; else it
declines and the generic codec (``bag/generic_cdr.py``) runs. A decoder returns ``None`` for
a buffer it does not fully recognise (the generic path then decodes it).

Example:
    >>> from spacecraft_fdi.interface import load_interface
    >>> enc = message_codec("sensor_msgs/msg/JointState").encoder(
    ...     load_interface().stream("wheels"))
    >>> enc is None or isinstance(enc(1_000_000_000, (1.0, 2.0, 3.0)), bytes)
    True
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from spacecraft_fdi.bag.codecs import Decoded, Decoder, Encoder, message_codec, register_codec
from spacecraft_fdi.contract import StampSource, Stream
from spacecraft_fdi.interface.fieldpath import parse_path

_GIGA = 1_000_000_000


def _keys(stream: Stream) -> tuple[str, ...]:
    return tuple(dict.fromkeys(c.path.key for c in stream.channels if c.path.key is not None))


class Vector3Codec:
    """Imu (``angular_velocity.x/y/z``) or Vector3Stamped (``vector.x/y/z``): any subset of
    the three axes in any order."""

    def __init__(self, msgtype: str, base: str) -> None:
        self.msgtype = msgtype
        self.base = base

    def decoder(self, stream: Stream, schema: str | bytes | None) -> Decoder | None:
        from spacecraft_fdi.bag import cdr

        if stream.stamp is StampSource.RECEIPT or not cdr.schema_matches(self.msgtype, schema):
            return None
        base = self.base
        axes = {f"{base}.x": 2, f"{base}.y": 3, f"{base}.z": 4}
        paths = [c.path.text for c in stream.channels]
        if not all(p in axes for p in paths):
            return None
        pick = tuple(axes[p] for p in paths)
        dec = cdr.decode_imu_angular_velocity if base == "angular_velocity" \
            else cdr.decode_vector3_stamped

        if len(pick) == 3:
            a, b, c = pick

            def vec3(data: bytes) -> Decoded | None:
                r = dec(data)
                if r is None:
                    return None
                return r[0] * _GIGA + r[1], (r[a], r[b], r[c])
            return vec3

        def vec(data: bytes) -> Decoded | None:
            r = dec(data)
            if r is None:
                return None
            return r[0] * _GIGA + r[1], tuple(r[i] for i in pick)
        return vec

    def encoder(self, stream: Stream) -> Encoder | None:
        from spacecraft_fdi.bag import cdr

        st = stream
        paths = [c.path.text for c in st.channels]
        frame = st.frame_id
        div, giga = divmod, _GIGA
        base = self.base
        axes = {f"{base}.x": 0, f"{base}.y": 1, f"{base}.z": 2}
        if not all(p in axes for p in paths) or not cdr.layout_matches(st.msgtype):
            return None
        put = tuple(axes[p] for p in paths)
        if base == "vector":
            if st.constants:
                return None
            v3s = cdr.encode_vector3_stamped

            def vec(ns: int, v: Sequence[float]) -> bytes:
                xyz = [0.0, 0.0, 0.0]
                for i, x in zip(put, v, strict=True):
                    xyz[i] = float(x)
                sec, nsec = div(ns, giga)
                return v3s(sec, nsec, frame, xyz[0], xyz[1], xyz[2])
            return vec
        cov = {"orientation_covariance": [0.0] * 9,
               "linear_acceleration_covariance": [0.0] * 9}
        for key, val in st.constants.items():
            cp = parse_path(key)
            if cp.steps[0] not in cov or cp.index is None or len(cp.steps) != 1:
                return None
            cov[cp.steps[0]][cp.index] = float(val)
        ocov = tuple(cov["orientation_covariance"])
        lcov = tuple(cov["linear_acceleration_covariance"])
        imu = cdr.encode_imu
        ident, zero9, zero3 = (0.0, 0.0, 0.0, 1.0), (0.0,) * 9, (0.0, 0.0, 0.0)

        def gyro(ns: int, v: Sequence[float]) -> bytes:
            xyz = [0.0, 0.0, 0.0]
            for i, x in zip(put, v, strict=True):
                xyz[i] = float(x)
            sec, nsec = div(ns, giga)
            return imu(sec, nsec, frame, ident, ocov, xyz, zero9, zero3, lcov)
        return gyro


class JointStateCodec:
    """JointState velocities by joint name (``velocity[wheel1]``...), the message's names
    exactly the stream's keys in order."""

    msgtype = "sensor_msgs/msg/JointState"

    def decoder(self, stream: Stream, schema: str | bytes | None) -> Decoder | None:
        from spacecraft_fdi.bag import cdr

        if stream.stamp is StampSource.RECEIPT or not cdr.schema_matches(self.msgtype, schema):
            return None
        paths = [c.path for c in stream.channels]
        if not all(p.key is not None and p.steps == ("velocity",) for p in paths):
            return None
        js = cdr.decoder("decode_joint_state")
        keys = _keys(stream)
        order = tuple(keys.index(p.key) for p in paths if p.key is not None)

        if order == tuple(range(len(keys))):
            def joints_all(data: bytes) -> Decoded | None:
                r = js(data)
                if r is None or r[2] != keys or len(r[4]) != len(keys):
                    return None
                return r[0] * _GIGA + r[1], r[4]
            return joints_all

        def joints(data: bytes) -> Decoded | None:
            r = js(data)
            if r is None or r[2] != keys or len(r[4]) != len(keys):
                return None
            vel = r[4]
            return r[0] * _GIGA + r[1], tuple(vel[i] for i in order)
        return joints

    def encoder(self, stream: Stream) -> Encoder | None:
        from spacecraft_fdi.bag import cdr

        st = stream
        paths = [c.path for c in st.channels]
        if st.constants or not all(p.key is not None and p.steps == ("velocity",)
                                   for p in paths) or not cdr.layout_matches(st.msgtype):
            return None
        js = cdr.encode_joint_state
        keys = _keys(st)
        where = tuple(keys.index(p.key) for p in paths if p.key is not None)
        n = len(keys)
        frame = st.frame_id
        div, giga = divmod, _GIGA

        def joints(ns: int, v: Sequence[float]) -> bytes:
            vel = [math.nan] * n
            for i, x in zip(where, v, strict=True):
                vel[i] = float(x)
            sec, nsec = div(ns, giga)
            return js(sec, nsec, frame, keys, (), vel, ())
        return joints


register_codec("sensor_msgs/msg/Imu", Vector3Codec("sensor_msgs/msg/Imu", "angular_velocity"))
register_codec("geometry_msgs/msg/Vector3Stamped",
               Vector3Codec("geometry_msgs/msg/Vector3Stamped", "vector"))
register_codec("sensor_msgs/msg/JointState", JointStateCodec())

__all__ = ["JointStateCodec", "Vector3Codec", "message_codec"]
