image: paper_medium_03.png
resolution: 0.25
origin:
- 0.0
- 0.0
- 0.0
mode: raw
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
labels:
  sand: 0
  hard: 1
  coral: 2
targets: paper_medium_03_targets.csv
seed: 2003
name: paper_medium_03
