image: medium_03.png
resolution: 0.25
origin:
- 0.0
- 0.0
- 0.0
labels:
  sand: 0
  hard: 1
  coral: 2
targets: medium_03_targets.csv
seed: 203
name: medium_03
