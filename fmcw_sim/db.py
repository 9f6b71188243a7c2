"""dB conventions: power units and their conversions, the map floor, and dB <-> [0, 1]
with a dynamic range the caller gives (never guessed). See :mod:`fmcw_sim._src.db`."""

from ._src.db import MAP_FLOOR_DB, POWER_UNITS, DynamicRange, convert_db, db_offset, db_to_power, power_to_db

__all__ = ["MAP_FLOOR_DB", "POWER_UNITS", "DynamicRange", "convert_db", "db_offset", "db_to_power", "power_to_db"]
