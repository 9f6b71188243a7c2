# Three point targets on the paper's radar (NXP TEF810X preset, NOTES.md §1):
# one approaching, one receding at a fractional bin, one static reflector.
radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
frames: 5
seed: 7
targets:
  - type: point
    position_m: [6.05, 0.0, 1.0]     # radar boresight is +x, z is up
    velocity_mps: [-2.5, 0.0, 0.0]   # approaching: negative radial velocity
    rcs_dbsm: 0.0
  - type: point
    position_m: [3.33, 1.0, 1.0]
    velocity_mps: [1.2, 0.4, 0.0]
    rcs_dbsm: -5.0
  - type: point
    position_m: [9.0, -2.0, 1.0]
    rcs_dbsm: 10.0
noise: {thermal: true}
