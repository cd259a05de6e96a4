"""This thread's hardware counters (cycles, instructions, L1 misses) through Linux's perf_event_open.

For the runner benchmark: a VM's neighbours move its clock by more than the 1-2 % being priced,
while the instructions a loop runs do not move, and its cycles and cache misses say where time
beyond them goes. The `perf` tool counts whole processes, not the single rollouts a pair
compares, and PAPI's Python wheel (python_papi 6.0.0.2, measured here) refuses every preset event
on this AMD family 25 model 17 VM (PAPI_EMISC), so the syscall is made through ctypes. A machine
with no PMU exposed (many VMs) or `kernel.perf_event_paranoid` > 2 raises `CountersUnavailable`.
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import os
import platform
import struct

# perf_event_attr (its first 64 bytes, PERF_ATTR_SIZE_VER0): type, size, config, sample_period,
# sample_type, read_format, flag bits, wakeup_events, bp_type, config1.
_ATTR = struct.Struct("IIQQQQQIIQ")
_SYSCALL = {"x86_64": 298, "aarch64": 241}
_HARDWARE, _HW_CACHE = 0, 3
_FORMAT = 1 | 2 | 8  # TOTAL_TIME_ENABLED | TOTAL_TIME_RUNNING | GROUP: one read gives every count
_DISABLED, _EXCLUDE_KERNEL, _EXCLUDE_HV = 1, 1 << 5, 1 << 6  # perf_event_attr flag bits
_ENABLE, _RESET = 0x2400, 0x2403  # ioctls PERF_EVENT_IOC_ENABLE / _RESET

# name -> (type, config); cache events: cache id | op (read: 0) << 8 | result (miss: 1) << 16
EVENTS = {
    "cycles": (_HARDWARE, 0),
    "instructions": (_HARDWARE, 1),
    "L1 instruction misses": (_HW_CACHE, 1 | 1 << 16),
    "L1 data misses": (_HW_CACHE, 0 | 1 << 16),
}


class CountersUnavailable(RuntimeError):
    pass


class ThreadCounters:
    """Counts `EVENTS` for the calling thread, as one group: scheduled together, so the counts cover
    the same instants. User and kernel time where this user may count the kernel (root, or
    `perf_event_paranoid` <= 1), else user time alone: `scope` says which. `read()` -> {name: count},
    scaled if the kernel multiplexed the group."""

    def __init__(self, events: dict | None = None):
        self.events = dict(events or EVENTS)
        self.names = list(self.events)
        nr = _SYSCALL.get(platform.machine())
        if nr is None:
            raise CountersUnavailable(f"perf_event_open's syscall number is not known here ({platform.machine()})")
        self._libc = ctypes.CDLL(None, use_errno=True)
        self._fds: list[int] = []
        for scope, flags in (("user + kernel", _DISABLED), ("user", _DISABLED | _EXCLUDE_KERNEL | _EXCLUDE_HV)):
            err = self._open(nr, flags)
            if not err:
                self.scope = scope
                break
            if err not in (errno.EACCES, errno.EPERM):
                break
        if err:
            raise CountersUnavailable(f"perf_event_open: {os.strerror(err)} (no PMU exposed to this machine, "
                                      "or kernel.perf_event_paranoid > 2)")
        fcntl.ioctl(self._fds[0], _RESET, 1)  # 1: PERF_IOC_FLAG_GROUP, the whole group
        fcntl.ioctl(self._fds[0], _ENABLE, 1)
        self._layout = struct.Struct(f"{3 + len(self.names)}Q")

    def _open(self, nr: int, flags: int) -> int:
        """Open the group with these flags: 0, or the errno that refused it (nothing left open)."""
        for typ, config in self.events.values():
            attr = ctypes.create_string_buffer(_ATTR.pack(typ, _ATTR.size, config, 0, 0, _FORMAT, flags, 0, 0, 0))
            fd = self._libc.syscall(nr, attr, 0, -1, self._fds[0] if self._fds else -1, 0)
            if fd < 0:
                err = ctypes.get_errno()
                self.close()
                return err
            self._fds.append(fd)
        return 0

    def read(self) -> dict[str, float]:
        _, enabled, running, *values = self._layout.unpack(os.read(self._fds[0], self._layout.size))  # nr first
        scale = enabled / running if running else 0.0
        return {name: v * scale for name, v in zip(self.names, values, strict=True)}

    def close(self) -> None:
        for fd in self._fds:
            os.close(fd)
        self._fds = []
