#!/usr/bin/env python3
"""Bring the Delta stack up (plant, controller, trajectory; recorder on request) and print the metrics.

    scripts/bringup.py --controller fosmc --trajectory 1 --scenario nominal --duration 10

See ``--help`` and delta_bringup/bringup.py.
"""
import sys

from delta_bringup.bringup import main

if __name__ == '__main__':
    sys.exit(main())
