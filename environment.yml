# conda env create -f environment.yml   (then: conda activate ems)
# The same install as the README's setup line; constraints.txt pins torch==2.13.0.
name: ems
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -c constraints.txt
      - -e .[demo,dev,notebooks]
