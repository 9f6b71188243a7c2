# Two point targets on the TI xWR preset of shared/data/openradar (complex ADC,
# 2 TX x 4 RX TDM): a person-sized return approaching at 2 m and a receding one.
radar: {preset: openradar-xwr, position_m: [0, 0, 1]}
frames: 10
seed: 1
targets:
  - type: point
    position_m: [2.0, 0.3, 1.0]
    velocity_mps: [-0.66, 0.0, 0.0]
    rcs_dbsm: -1.4
  - type: point
    position_m: [4.1, -0.8, 1.0]
    velocity_mps: [0.6, 0.2, 0.0]
    rcs_dbsm: -5.0
noise: {thermal: true}
