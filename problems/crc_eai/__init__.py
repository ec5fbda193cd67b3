"""crc-eai: Xu and Li's 3-CRC error-amplification design problem (see crc-eai-spec.md)."""

from .problem import CrcEai

__all__ = ["CrcEai"]
