"""Exports of recordings to formats other tools read.

:mod:`lru_core.export.mcap_export` writes a v1 recording as MCAP with the Foxglove well-known
schemas, for Foxglove and Lichtblick (``lru export-mcap``); :mod:`lru_core.export.foxglove_messages`
holds the pure conversions from recording rows to those messages.
"""

from .mcap_export import ExportSummary, export_mcap

__all__ = ["ExportSummary", "export_mcap"]
