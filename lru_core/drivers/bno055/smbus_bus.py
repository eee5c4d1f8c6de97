"""The real I2C bus for a BNO055, through smbus2 (``/dev/i2c-N``).

Transport only: ≤ 32-byte reads go through ``read_i2c_block_data`` (smbus2 refuses more,
``I2C_SMBUS_BLOCK_MAX``); longer ones through one combined ``i2c_rdwr`` transfer (write the
register address, repeated start, read n bytes). ``OSError`` from the kernel passes through;
the driver decides what to retry.

On a Raspberry Pi the hardware I2C master mishandles the BNO055's clock stretching (bytes
corrupted silently, sensor-protocols.md §2.2): slow the bus
(``dtparam=i2c_arm_baudrate=10000``) or use the ``i2c-gpio`` overlay; the driver's sanity
checks catch what still gets through.
"""

from __future__ import annotations

from ...closing import ClosedOnExit
from .registers import I2C_ADDRESSES, SMBUS_BLOCK_MAX


class SmbusRegisterBus(ClosedOnExit):
    """A BNO055 at ``address`` on ``/dev/i2c-<bus_number>``."""

    def __init__(self, bus_number: int = 1, address: int = 0x28) -> None:
        if address not in I2C_ADDRESSES:
            raise ValueError(
                f"BNO055 address must be 0x28 or 0x29, not 0x{address:02X}"
            )
        from smbus2 import SMBus  # imported here so that tests and non-Linux hosts need no bus

        self.address = address
        self.bus_number = bus_number
        self._bus = SMBus(bus_number)

    def read(self, register: int, length: int) -> bytes:
        if length <= SMBUS_BLOCK_MAX:
            return bytes(self._bus.read_i2c_block_data(self.address, register, length))
        from smbus2 import i2c_msg

        write = i2c_msg.write(self.address, [register])
        read = i2c_msg.read(self.address, length)
        self._bus.i2c_rdwr(write, read)
        return bytes(read)

    def write(self, register: int, data: bytes) -> None:
        if len(data) == 1:
            self._bus.write_byte_data(self.address, register, data[0])
        else:
            self._bus.write_i2c_block_data(self.address, register, list(data))

    def close(self) -> None:
        self._bus.close()
