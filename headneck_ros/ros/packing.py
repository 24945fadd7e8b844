"""Batch serialisation of fixed-layout messages, byte for byte what rclpy's serializer writes.

rclpy serialises one Python message object at a time (~10 µs for an AccelStamped, plus ~6 µs
to fill the object); the node streams tens of thousands of messages per simulated second. A
message whose layout does not depend on its values (fixed strings, fixed sequence lengths)
differs from one sample to the next only in its numbers, so: fill a template once with unique
sentinel values, serialise it once with rclpy, find where each sentinel landed, and from then
on copy the template and write the numbers of a whole batch into those places with numpy.
The layout is rclpy's own (alignment, padding, encapsulation); nothing of CDR is re-implemented.
rclpy leaves alignment padding uninitialised (its bytes vary between calls); the template's
padding is zeroed, so a batch's bytes depend on its values only.
"""
from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from typing import Callable

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

_CDR_LE = b"\x00\x01"        # encapsulation: plain CDR, little endian
_ORIGIN = 4                  # CDR alignment is relative to the end of the encapsulation header
_SEC_SENTINEL = 0x5A17C0DE
_NSEC_SENTINEL = 0x3B9A1234  # < 1e9 like a real nanosec field


def _sentinels(n: int) -> np.ndarray:
    # distinct, tiny and negative: no real field of a template (0, 1, a length, a stamp) is one
    return -7.3e-301 * (1.0 + np.arange(n) / 2.0 ** 30)


def _locate(haystack: np.ndarray, needles: np.ndarray, what: str) -> np.ndarray:
    order = np.argsort(haystack, kind="stable")
    pos = np.searchsorted(haystack[order], needles)
    pos = np.minimum(pos, len(order) - 1)
    found = order[pos]
    if not np.array_equal(haystack[found], needles):
        raise ValueError(f"{what}: a value written by the fill function is not in the serialised "
                         f"message (is every value a float64 field of it?)")
    if np.unique(found).size != found.size or np.count_nonzero(np.isin(haystack, needles)) != needles.size:
        raise ValueError(f"{what}: a value landed in more than one place")
    return found


@contextmanager
def _stderr_silenced():
    """The C deserializer prints each failed parse to stderr; the search below expects failures."""
    sys.stderr.flush()
    saved, devnull = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)
    try:
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def _zero_padding(template: np.ndarray, msg, value_bytes: np.ndarray) -> np.ndarray:
    """The template with every byte zeroed that the message does not depend on (padding)."""
    out = bytearray(template.tobytes())
    with _stderr_silenced():
        _zero_ignored_bytes(out, msg, value_bytes)
    return np.frombuffer(bytes(out), np.uint8).copy()


def _zero_ignored_bytes(out: bytearray, msg, value_bytes: np.ndarray) -> None:
    for i in range(_ORIGIN, len(out)):
        if value_bytes[i] or out[i] == 0:
            continue
        kept, out[i] = out[i], 0
        try:
            same = deserialize_message(bytes(out), type(msg)) == msg
        except Exception:   # a length or a string byte: the bytes no longer parse
            same = False
        if not same:
            out[i] = kept


class FixedLayout:
    """Serialise batches of one message type whose layout does not depend on its values.

    make() returns a new message with every string and sequence length as all batches will
    have it (e.g. the frame_id, joint names); fill(msg, values) writes a vector of
    `n_values` floats into its float64 fields (the same function builds single messages, so
    the field mapping exists once). The message must have a std_msgs/Header as first field.
    """

    def __init__(self, make: Callable[[], object], fill: Callable[[object, np.ndarray], None],
                 n_values: int, name: str = ""):
        self.make, self.fill, self.n_values = make, fill, int(n_values)
        self.name = name or type(make()).__name__
        sentinels = _sentinels(self.n_values)
        msg = make()
        fill(msg, sentinels)
        msg.header.stamp.sec, msg.header.stamp.nanosec = _SEC_SENTINEL, _NSEC_SENTINEL
        template = np.frombuffer(serialize_message(msg), np.uint8).copy()
        if bytes(template[:2]) != _CDR_LE:
            raise ValueError(f"{self.name}: rclpy did not write little-endian CDR")
        self.size = template.size
        self.n_f64 = (self.size - _ORIGIN) // 8
        self.n_u32 = (self.size - _ORIGIN) // 4
        self.value_index = _locate(template[_ORIGIN:_ORIGIN + 8 * self.n_f64].view("<f8"), sentinels, self.name)
        words = template[_ORIGIN:_ORIGIN + 4 * self.n_u32].view("<u4")
        self.sec_index, self.nsec_index = _locate(
            words, np.array([_SEC_SENTINEL, _NSEC_SENTINEL], np.uint32), self.name + " header stamp")
        self.template = _zero_padding(template, msg, self._value_bytes())

    def _value_bytes(self) -> np.ndarray:
        mask = np.zeros(self.size, bool)
        for index, width in ((self.value_index, 8), (np.array([self.sec_index, self.nsec_index]), 4)):
            for k in range(width):
                mask[_ORIGIN + width * index + k] = True
        return mask

    def message(self, stamp_ns: int, values) -> object:
        """One message object (for callers that want objects, and for tests)."""
        msg = self.make()
        self.fill(msg, np.asarray(values, float))
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        return msg

    def pack(self, stamps_ns, values) -> list[bytes]:
        """Serialised messages for stamps_ns (n,) and values (n, n_values), in order."""
        stamps = np.asarray(stamps_ns, np.int64).reshape(-1)
        values = np.asarray(values, float).reshape(stamps.size, self.n_values)
        n = stamps.size
        if n == 0:
            return []
        if np.any(stamps < 0):
            raise ValueError(f"{self.name}: negative stamp")
        buf = np.empty((n, self.size), np.uint8)
        buf[:] = self.template
        buf[:, _ORIGIN:_ORIGIN + 8 * self.n_f64].view("<f8")[:, self.value_index] = values
        words = buf[:, _ORIGIN:_ORIGIN + 4 * self.n_u32].view("<u4")
        words[:, self.sec_index] = stamps // 1_000_000_000
        words[:, self.nsec_index] = stamps % 1_000_000_000
        blob, size = buf.tobytes(), self.size
        return [blob[i:i + size] for i in range(0, n * size, size)]
