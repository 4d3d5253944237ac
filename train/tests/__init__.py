"""Tests of the training code: /usr/bin/python3 -m unittest discover -t . -s train/tests (in the repository root)."""
