# A 4 s walk towards the radar, for spectrograms (fmcw-sim spectrogram walk_4s.yaml -o walk.png).
radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
frames: 80
seed: 16
targets:
  - type: pedestrian
    position_m: [10.0, 0.0, 0.0]
    heading_deg: 180
    speed_mps: 1.4
    height_m: 1.75
noise: {thermal: true}
