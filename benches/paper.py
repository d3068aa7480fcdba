"""Regenerate the paper's Table 1 and Figures 5-7 (see morseplan.experiments for the options).

python benches/paper.py --quick --out DIR          # seconds
python benches/paper.py --out docs/results          # the full grid
python benches/paper.py --scheduler tcp://host:8786 # on a Dask cluster
python benches/paper.py --diversity homotopy        # the users' diverse paths (default: the paper's rule)
"""

from morseplan.experiments import main

if __name__ == "__main__":
    raise SystemExit(main())
