"""TSS1 motion telegram: 27 ASCII bytes ``:XXAAAA MHHHHQMRRRR MPPPP<CR><LF>``.

Layout (TSS1 / "TSS DMS" as documented by NovAtel SPAN, Norwegian Subsea MRU, Reson and the
UHDAS MAHRS notes)::

    :   XX   AAAA   ␠   M HHHH   Q   M RRRR   ␠   M PPPP   CR LF
    1   2    4      1   1 4      1   1 4      1   1 4      2      = 27 bytes

What the LRU puts in each field (the "vessel" is the LRU body frame B: "bow" = B's +x,
toward the target; "port" = B's +y, to the left looking along x; see
:mod:`lru_core.frames`. If the LRU looks astern, "bow" is the vessel's stern):

* ``XX`` horizontal acceleration: magnitude of the horizontal acceleration of B's origin in
  L, unsigned hex, 1 LSB = 3.83 cm/s² (0…9.77 m/s²).
* ``AAAA`` vertical acceleration: acceleration along L's z, **positive up**, 16-bit two's
  complement hex, 1 LSB = 0.0625 cm/s² (±20.48 m/s²).
* ``M HHHH`` heave: ``z`` of the pose (L frame), **positive up** ("positive when elevated",
  "above datum"), sign ``' '``/``'-'`` and four digits in cm (±99.99 m).
* ``Q`` status, from :class:`~lru_core.types.PoseStatus` (TSS letters; upper case = settled,
  lower case = settling / unstable):

  ========================  ======  ========================================================
  PoseStatus                letter  TSS meaning used
  ========================  ======  ========================================================
  OK                        ``F``   fully aided, settled: laser updates aid position+heading
  INITIALISING              ``f``   fully aided, still settling (no reference / converging)
  DEGRADED                  ``U``   unaided (IMU only, covariance growing), data still usable
  LOST                      ``u``   unaided and not to be trusted
  ========================  ======  ========================================================

* ``M RRRR`` roll as TSS1 defines it, ``asin(sin roll · cos pitch)`` (the angle of B's y axis
  to the horizon), **positive port (B +y) up** — the same sign as our roll; 0.01°.
* ``M PPPP`` pitch, **positive bow (B +x) up** — the *negative* of our ZYX pitch (ours is
  positive nose down, a right-handed rotation about +y = left); 0.01°.

While the console's output gate is off (``valid=False``) the letter is sent in lower case
whatever the status, so a receiver never takes an ungated pose as settled.

Values beyond a field's range are clamped to its limit; a non-finite pose raises
:class:`~lru_core.telegrams.errors.TelegramEncodeError`.
"""

from __future__ import annotations

import math

from ..types import Pose, PoseStatus
from .errors import require_finite_pose

TSS1_LENGTH = 27
HORIZONTAL_ACCEL_LSB_M_S2 = 0.0383
VERTICAL_ACCEL_LSB_M_S2 = 0.000625
HEAVE_LSB_M = 0.01
ANGLE_LSB_DEG = 0.01

TSS1_STATUS = {
    PoseStatus.OK: "F",
    PoseStatus.INITIALISING: "f",
    PoseStatus.DEGRADED: "U",
    PoseStatus.LOST: "u",
}
"""Status letter per pose status (see module docstring)."""


class Tss1ParseError(ValueError):
    """Bytes that are not a 27-byte TSS1 telegram."""


def tss1_roll(roll: float, pitch: float) -> float:
    """TSS1 roll from ZYX roll and pitch (rad): ``asin(sin roll · cos pitch)``, rad."""
    return math.asin(max(-1.0, min(1.0, math.sin(roll) * math.cos(pitch))))


def _signed_digits(value: float, lsb: float) -> str:
    counts = max(-9999, min(9999, round(value / lsb)))
    return f"{'-' if counts < 0 else ' '}{abs(counts):04d}"


def encode_tss1(
    pose: Pose,
    horizontal_accel_m_s2: float = 0.0,
    vertical_accel_m_s2: float = 0.0,
    *,
    valid: bool = True,
) -> bytes:
    """The 27-byte TSS1 telegram for ``pose`` (accelerations in L, m/s², z up).

    ``valid=False`` (the console's output gate is off) sends the status letter in lower
    case, TSS's "not settled / do not use": ``F`` becomes ``f``, ``U`` becomes ``u``.

    Raises :class:`TelegramEncodeError` for a non-finite pose; non-finite accelerations are
    sent as 0.
    """
    require_finite_pose(pose, "TSS1")
    if not math.isfinite(horizontal_accel_m_s2):
        horizontal_accel_m_s2 = 0.0
    if not math.isfinite(vertical_accel_m_s2):
        vertical_accel_m_s2 = 0.0
    roll, pitch = float(pose.rpy[0]), float(pose.rpy[1])
    status = TSS1_STATUS[PoseStatus(pose.status)]
    h_counts = min(255, round(abs(horizontal_accel_m_s2) / HORIZONTAL_ACCEL_LSB_M_S2))
    v_counts = max(-32768, min(32767, round(vertical_accel_m_s2 / VERTICAL_ACCEL_LSB_M_S2)))
    text = (
        f":{h_counts:02X}{v_counts & 0xFFFF:04X}"
        f" {_signed_digits(float(pose.position[2]), HEAVE_LSB_M)}"
        f"{status if valid else status.lower()}"
        f"{_signed_digits(math.degrees(tss1_roll(roll, pitch)), ANGLE_LSB_DEG)}"
        f" {_signed_digits(-math.degrees(pitch), ANGLE_LSB_DEG)}\r\n"
    )
    data = text.encode("ascii")
    assert len(data) == TSS1_LENGTH
    return data


def parse_tss1(data: bytes) -> dict[str, float | str]:
    """Decode a TSS1 telegram into its fields in SI/degrees (for tests and monitoring).

    Returns ``horizontal_accel_m_s2``, ``vertical_accel_m_s2``, ``heave_m`` (up),
    ``status``, ``roll_deg`` (port up) and ``pitch_deg`` (bow up).
    """
    if len(data) != TSS1_LENGTH or data[:1] != b":" or data[-2:] != b"\r\n":
        raise Tss1ParseError("TSS1 is 27 bytes from ':' to CR LF")
    try:
        text = data.decode("ascii")
        h = int(text[1:3], 16)
        v = int(text[3:7], 16)
        if text[7] != " " or text[19] != " ":
            raise ValueError("missing space")
        heave = _parse_signed(text[8:13])
        roll = _parse_signed(text[14:19])
        pitch = _parse_signed(text[20:25])
    except (UnicodeDecodeError, ValueError) as err:
        raise Tss1ParseError(f"bad TSS1 field: {err}") from None
    if v >= 0x8000:
        v -= 0x10000
    return {
        "horizontal_accel_m_s2": h * HORIZONTAL_ACCEL_LSB_M_S2,
        "vertical_accel_m_s2": v * VERTICAL_ACCEL_LSB_M_S2,
        "heave_m": heave * HEAVE_LSB_M,
        "status": text[13],
        "roll_deg": roll * ANGLE_LSB_DEG,
        "pitch_deg": pitch * ANGLE_LSB_DEG,
    }


def _parse_signed(field: str) -> int:
    if field[0] not in " -" or not field[1:].isdigit():
        raise ValueError(f"{field!r} is not a signed 4-digit field")
    return -int(field[1:]) if field[0] == "-" else int(field[1:])
