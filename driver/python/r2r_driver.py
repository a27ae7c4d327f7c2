"""r2r_driver: a relay driver for r2rd in Python, over libr2r-driver (include/r2r/driver.h) through ctypes.

The library does the protocol (connection, hello, profiles, captures, the durable spool and its replay,
heartbeats); the driver's code does the physics. A driver is

    with r2r_driver.Driver(socket, name="my-daq", f_s=100e3, samples=800, power_up_R_hat=50.0) as d:
        while True:
            p = d.request(timeout=5.0)          # a Profile, or None (timeout, disconnected: call again)
            i = play(p.u)                       # the DAQ: u[k] held over [t_k, t_k+1), i(t_k+) sampled
            d.capture(p, i, R_hat=...)          # spooled, then sent; kept until r2rd acknowledges it

The library is found as $R2R_DRIVER_LIBRARY, else libr2r-driver.so.0 on the loader's path.
"""

import ctypes
import math
import os

OK, TIMEOUT, DISCONNECTED, REFUSED, SHUTTING_DOWN, ERROR, FULL = range(7)

IMPACT_SENSOR, SENSES_CLOSED, TRACKS_FLUX = 1, 2, 4
IMPACT_MEASURED, CLOSED_KNOWN, CLOSED, PULL_IN_APPLIED, FAILURE_KNOWN, FAILURE = 1, 2, 4, 8, 16, 32

_dp = ctypes.POINTER(ctypes.c_double)


class _Config(ctypes.Structure):
    _fields_ = [("struct_size", ctypes.c_uint32), ("socket_path", ctypes.c_char_p), ("name", ctypes.c_char_p),
                ("spool_dir", ctypes.c_char_p), ("capabilities", ctypes.c_uint32),
                ("power_up_R_hat", ctypes.c_double), ("f_s", ctypes.c_double), ("samples", ctypes.c_uint32),
                ("reconnect_delay", ctypes.c_double), ("io_timeout", ctypes.c_double),
                ("welcome_timeout", ctypes.c_double)]


class _Welcome(ctypes.Structure):
    _fields_ = [("last_durable", ctypes.c_int64), ("max_unacked", ctypes.c_uint32),
                ("capture_timeout", ctypes.c_double), ("heartbeat_interval", ctypes.c_double),
                ("flux_actuation", ctypes.c_int), ("pull_in_follows", ctypes.c_int), ("has_limits", ctypes.c_int),
                ("u_min", ctypes.c_double), ("u_max", ctypes.c_double), ("pull_in_voltage", ctypes.c_double),
                ("pull_in_duration", ctypes.c_double), ("max_impact_speed", ctypes.c_double)]


class _Profile(ctypes.Structure):
    _fields_ = [("operation", ctypes.c_int64), ("samples", ctypes.c_uint32), ("profile_crc", ctypes.c_uint32),
                ("flux", ctypes.c_int), ("u", _dp), ("x3_ref", _dp), ("R_hat", ctypes.c_double),
                ("pull_in", ctypes.c_int), ("pull_in_voltage", ctypes.c_double),
                ("pull_in_duration", ctypes.c_double)]


class _Capture(ctypes.Structure):
    _fields_ = [("flags", ctypes.c_uint32), ("R_hat", ctypes.c_double), ("v_c", ctypes.c_double),
                ("v_c_first", ctypes.c_double), ("i", _dp), ("u", _dp), ("clipped", ctypes.c_uint32)]


class _Stats(ctypes.Structure):
    _fields_ = [(n, ctypes.c_int64) for n in
                ("acknowledged", "duplicates", "rejected", "replayed", "reconnects", "faults_received", "unacked")]


def _load():
    lib = ctypes.CDLL(os.environ.get("R2R_DRIVER_LIBRARY", "libr2r-driver.so.0"))
    lib.r2r_driver_open.restype = ctypes.c_void_p
    lib.r2r_driver_open.argtypes = [ctypes.POINTER(_Config), ctypes.c_char_p, ctypes.c_size_t]
    lib.r2r_driver_close.argtypes = [ctypes.c_void_p]
    lib.r2r_driver_request.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Profile), ctypes.c_double]
    lib.r2r_driver_capture.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Profile), ctypes.POINTER(_Capture)]
    lib.r2r_driver_fault.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.c_char_p]
    lib.r2r_driver_poll.argtypes = [ctypes.c_void_p, ctypes.c_double]
    lib.r2r_driver_get_welcome.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Welcome)]
    lib.r2r_driver_get_stats.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Stats)]
    lib.r2r_driver_last_error.restype = ctypes.c_char_p
    lib.r2r_driver_last_error.argtypes = [ctypes.c_void_p]
    lib.r2r_driver_version.restype = ctypes.c_char_p
    return lib


_lib = _load()


class Refused(Exception):
    """r2rd refused this driver for good (version, capability, implausible hello, another window)."""


class Error(Exception):
    """A bad argument or a spool failure."""


class Profile:
    """One operation to play: u (V over [t_k, t_k+1)); for a flux profile also x3_ref (Wb) and R_hat (Ω)."""

    def __init__(self, raw):
        self._raw = raw
        n = raw.samples
        self.operation, self.samples, self.flux = raw.operation, n, bool(raw.flux)
        self.u = raw.u[:n]
        self.x3_ref = raw.x3_ref[:n] if raw.flux else None
        self.R_hat = raw.R_hat
        self.pull_in = bool(raw.pull_in)
        self.pull_in_voltage, self.pull_in_duration = raw.pull_in_voltage, raw.pull_in_duration


class Driver:
    def __init__(self, socket, name, f_s, samples, power_up_R_hat=math.nan, capabilities=0, spool_dir=None,
                 reconnect_delay=0.2):
        c = _Config(ctypes.sizeof(_Config), socket.encode(), name.encode(),
                    spool_dir.encode() if spool_dir else None, capabilities, power_up_R_hat, f_s, samples,
                    reconnect_delay, 0.0, 0.0)
        err = ctypes.create_string_buffer(512)
        self._d = _lib.r2r_driver_open(ctypes.byref(c), err, len(err))
        if not self._d:
            raise Error(err.value.decode(errors="replace"))
        self._n = samples
        self._i = (ctypes.c_double * samples)()
        self._u = (ctypes.c_double * samples)()

    def close(self):
        if self._d:
            _lib.r2r_driver_close(self._d)
            self._d = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def last_error(self):
        return _lib.r2r_driver_last_error(self._d).decode(errors="replace")

    def _check(self, rc):
        if rc == REFUSED:
            raise Refused(self.last_error())
        if rc == ERROR:
            raise Error(self.last_error())
        return rc

    def request(self, timeout=5.0):
        """The next Profile, or None (timeout, disconnected, full, shutting down: the status is in .status)."""
        raw = _Profile()
        self.status = self._check(_lib.r2r_driver_request(self._d, ctypes.byref(raw), timeout))
        return Profile(raw) if self.status == OK else None

    def capture(self, profile, i, R_hat=math.nan, flags=0, v_c=math.nan, v_c_first=math.nan, u=None, clipped=0):
        """Spools and sends the capture of `profile`: i[k] = i(t_k+) in A; u: the applied voltage (flux)."""
        if len(i) != self._n or (u is not None and len(u) != self._n):
            raise Error("a capture has %d samples" % self._n)
        self._i[:] = i
        up = None
        if u is not None:
            self._u[:] = u
            up = self._u
        c = _Capture(flags, R_hat, v_c, v_c_first, self._i, up, clipped)
        return self._check(_lib.r2r_driver_capture(self._d, ctypes.byref(profile._raw), ctypes.byref(c)))

    def fault(self, operation, message):
        return self._check(_lib.r2r_driver_fault(self._d, operation, message.encode()))

    def poll(self, timeout=0.1):
        return self._check(_lib.r2r_driver_poll(self._d, timeout))

    def welcome(self):
        w = _Welcome()
        if _lib.r2r_driver_get_welcome(self._d, ctypes.byref(w)) != OK:
            return None
        return {f: getattr(w, f) for f, _ in _Welcome._fields_}

    def stats(self):
        s = _Stats()
        _lib.r2r_driver_get_stats(self._d, ctypes.byref(s))
        return {f: getattr(s, f) for f, _ in _Stats._fields_}


def version():
    return _lib.r2r_driver_version().decode()
