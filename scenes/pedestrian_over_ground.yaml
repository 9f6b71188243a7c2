# A pedestrian walking towards the radar over concrete ground, ray traced (Sionna RT):
# every body segment is seen directly and via the ground on each leg
# (radar -> ground -> limb -> radar and the reverse), so the return fades and
# recovers with range as the two-ray model predicts. The ground also returns a
# static, zero-Doppler line at the radar's height (the specular return straight
# below the radar, 48 dB down the preset antenna's lobe).
radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
frames: 5
seed: 21
backend: raytrace   # what computes the paths (auto: the image method from tolerance_db 0.85, its measured error)
fidelity: auto      # the level and the re-tracing interval from the error budget (tolerance_db, 0.5 dB)
targets:
  - type: pedestrian
    position_m: [8.0, 0.3, 0.0]
    heading_deg: 180
    speed_mps: 1.4
    height_m: 1.75
environment:
  ground: {height_m: 0.0, material: concrete}   # ITU-R P.2040 concrete: eps_r 5.24, 1.38 S/m at 77 GHz
noise: {thermal: true}
