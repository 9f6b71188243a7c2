"""compare: scores neural, simulated and measured RD maps against each other.

Not implemented yet: no issue has been taken for it. It will read datasets in the
layout of :mod:`fmcw_sim`.
"""
