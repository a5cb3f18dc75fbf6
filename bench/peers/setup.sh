#!/bin/sh
# A bench environment of the peers the fleet bench compares against: VMAS (its PyPI package,
# which brings torch) and JaxRobotarium (jax on CPU, and the simulator from a checkout of its
# repository and of its robotarium_python_simulator submodule: neither is on PyPI). Never the
# project's own environment.
#
#   sh bench/peers/setup.sh [VENV]                 # default /tmp/microbot-arena-peers
#   PYTHON=.venv/bin/python sh bench/peers/setup.sh
#   JAXROBOTARIUM_SRC=path/to/JaxRobotarium ROBOTARIUM_SIM_SRC=path/to/simulator sh bench/peers/setup.sh
#   PYTHONPATH=$ROBOTARIUM_SIM_SRC VENV/bin/python bench/peers/bench_peers.py
#
# The venv is made without pip (a Python without ensurepip can make it), and PYTHON's own pip
# installs into it (pip --python).
set -eu
VENV=${1:-/tmp/microbot-arena-peers}
PYTHON=${PYTHON:-python3}
"$PYTHON" -m venv --without-pip "$VENV"
install() { "$PYTHON" -m pip --python "$VENV/bin/python" install "$@"; }
install "vmas>=1.5,<2"
install "jax[cpu]>=0.4"
if [ -n "${JAXROBOTARIUM_SRC:-}" ] && [ -n "${ROBOTARIUM_SIM_SRC:-}" ]; then
    # jaxopt: the simulator's barrier certificates import it without declaring it
    install jaxopt "$ROBOTARIUM_SIM_SRC" "$JAXROBOTARIUM_SRC"
else
    echo "JaxRobotarium: set JAXROBOTARIUM_SRC and ROBOTARIUM_SIM_SRC to checkouts of" \
        "GT-STAR-Lab/JaxRobotarium and of its simulator submodule (neither is on PyPI)" >&2
fi
