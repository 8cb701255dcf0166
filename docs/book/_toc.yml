# The order of the site: the course, the report of the run it shows, the detail pages of docs/.
# build.py copies the notebooks and the report beside this file, and docs/*.md under docs/.
# The course opens with its notation and closes with its recap, two pages of docs/.
format: jb-book
root: intro
parts:
  - caption: The course
    chapters:
      - file: docs/notation
      - file: 01-data-conversion
      - file: 02-encodings
      - file: 03-models
      - file: 04-training
      - file: 05-evaluation
      - file: 06-ablations
      - file: 07-learned-prior
      - file: 08-robustness
      - file: 09-learning-curve
      - file: docs/recap
  - caption: The reproduction
    chapters:
      - file: REPORT
  - caption: Documentation
    chapters:
      - file: docs/recipe
      - file: docs/learning-curve
      - file: docs/profiles
      - file: docs/paper-profile
      - file: docs/tables
      - file: docs/speed
      - file: docs/synthetic-kitti
      - file: docs/real-kitti
      - file: docs/command-line
      - file: docs/gpu
      - file: docs/development
