"""Executes a notebook headless (nbclient) and fails on any error: python run_notebook.py NB."""

import pathlib
import sys

import nbformat
from nbclient import NotebookClient


def main() -> None:
    path = pathlib.Path(sys.argv[1]).resolve()
    nb = nbformat.read(path, as_version=4)
    # Run in the notebook's folder, as Jupyter does; outputs stay in memory (the file is kept
    # without outputs).
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}).execute()
    print(f"{path.name}: {len(nb.cells)} cells executed")


if __name__ == "__main__":
    main()
