"""Motion telegrams for the gangway control: TSS1, ``$PSXN,23`` and JSON, plus a UDP sender.

Encoders are pure functions of a :class:`~lru_core.types.Pose`; each module's docstring
gives every field's unit and sign. TSS1 and ``$PSXN,23`` use the marine conventions (roll
positive port up, pitch positive bow up; TSS1 heave positive up, PSXN heave positive down)
applied to the LRU body frame B, whose +x ("bow") points toward the target; JSON keeps our
own frames.
"""

from .errors import TelegramEncodeError
from .json_state import (
    JsonStateError,
    decode_json_state,
    encode_json_state,
    json_state,
    pose_from_json_state,
)
from .nmea import nmea_checksum, nmea_sentence
from .psxn import encode_psxn23, format_psxn23, psxn23_fields
from .sender import TelegramSender, TelegramSenderStats
from .tss1 import TSS1_LENGTH, TSS1_STATUS, Tss1ParseError, encode_tss1, parse_tss1, tss1_roll

__all__ = [
    "JsonStateError",
    "TSS1_LENGTH",
    "TSS1_STATUS",
    "TelegramEncodeError",
    "TelegramSender",
    "TelegramSenderStats",
    "Tss1ParseError",
    "decode_json_state",
    "encode_json_state",
    "encode_psxn23",
    "encode_tss1",
    "format_psxn23",
    "json_state",
    "pose_from_json_state",
    "nmea_checksum",
    "nmea_sentence",
    "parse_tss1",
    "psxn23_fields",
    "tss1_roll",
]
