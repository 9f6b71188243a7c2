"""neural_gen: the Generator-Predictor of de Oliveira & Bekooij (RadarConf 2020).

Not implemented yet: no issue has been taken for it. It will read and write the
dataset layout of :mod:`fmcw_sim` (``source: neural``).
"""
