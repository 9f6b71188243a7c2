# A 4 s ride towards the radar at 9 km/h, for spectrograms: the wheel band [0, 2 v]
# stays inside +-v_max; pedalling legs at cadence = wheel rate / gear ratio.
radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
frames: 80
seed: 17
targets:
  - type: cyclist
    position_m: [12.3, 0.5, 0.0]
    heading_deg: 180
    speed_mps: 2.5
    n_spokes: 32
    gear_ratio: 2.0
noise: {thermal: true}
