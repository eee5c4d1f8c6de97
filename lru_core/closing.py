"""Context-manager mixins for the resources that open on construction or on ``start()``."""

from __future__ import annotations

from typing import Self


class ClosedOnExit:
    """``with obj:`` yields ``obj``; leaving the block calls ``obj.close()``."""

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class StoppedOnExit:
    """``with obj:`` calls ``obj.start()`` and yields what it returns; leaving the block
    calls ``obj.stop()``."""

    def start(self) -> Self:
        raise NotImplementedError

    def stop(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
