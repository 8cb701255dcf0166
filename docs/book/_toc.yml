# The order of the course; the notebooks and the report are copied beside this file by build.py.
format: jb-book
root: intro
chapters:
  - file: 01-data-conversion
  - file: 02-encodings
  - file: 03-models
  - file: 04-training
  - file: 05-evaluation
  - file: 06-ablations
  - file: 07-learned-prior
  - file: 08-robustness
  - file: 09-learning-curve
  - file: REPORT
