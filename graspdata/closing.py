"""``Closing``: a ``with`` block for any object that has a ``close()`` method."""

from __future__ import annotations

from typing import Self


class Closing:
    """A base whose ``with`` block returns the object and closes it at the block's end."""

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
