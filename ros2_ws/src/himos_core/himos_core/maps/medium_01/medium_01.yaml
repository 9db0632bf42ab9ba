image: medium_01.png
resolution: 0.25
origin:
- 0.0
- 0.0
- 0.0
labels:
  sand: 0
  hard: 1
  coral: 2
targets: medium_01_targets.csv
seed: 201
name: medium_01
