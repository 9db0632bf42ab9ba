image: hard_01.png
resolution: 0.25
origin:
- 0.0
- 0.0
- 0.0
labels:
  sand: 0
  hard: 1
  coral: 2
targets: hard_01_targets.csv
seed: 301
name: hard_01
