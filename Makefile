# The two commands a newcomer types: `make run` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test
# (Material's banner about its successor, on every build, says nothing about this site.)
MKDOCS := NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs
COMPILED := $(VENV)/.compiled
# The suite keeps its test modules as pytest rewrote them (their bytecode), whatever the
# environment says of bytecode: else each worker rewrites every test module's asserts again,
# 5 of its 10 s of collecting.
PYTEST := env -u PYTHONDONTWRITEBYTECODE $(BIN)/python -m pytest -q -n auto --dist loadgroup
# Every module that marks a kernel (the pattern of stack/kernel_source.py), and the build.
KERNELS := stack/compiled.py stack/kernel_build.py stack/kernel_source.py \
	$(shell grep -rlE --include='*.py' --exclude-dir=tests --exclude-dir=.venv --exclude-dir=build --exclude-dir=runs '^@(entry|inner)\b' .)

.PHONY: run test lint docs wheels wheel-check bench clean firmware

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# The main job needs the package alone; the tests add their tools, the docs' and Ray.
$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $(STAMP)

$(TEST_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[test,docs,cluster]"
	touch $(TEST_STAMP)

# The kernels again whenever their source changes (a stale build is never used: see
# stack/compiled.py).
$(COMPILED): $(STAMP) $(KERNELS)
	$(BIN)/python -m arena.precompile
	touch $(COMPILED)

run: $(COMPILED)
	$(BIN)/arena run four_robots

# The type check and the docs' build (half a minute on a fresh clone) run beside the tests,
# which leave a core free while they wait on browsers, Ray and the real-time tables; what they
# said is shown after the tests, and either failing fails the target.
test: $(COMPILED) $(TEST_STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	@{ $(BIN)/mypy && $(MKDOCS) build --strict --quiet --site-dir $(VENV)/site; } > $(VENV)/checks.log 2>&1 & checks=$$!; \
	$(PYTEST); tests=$$?; \
	wait $$checks; checked=$$?; \
	echo "--- the type check and the docs' build:"; cat $(VENV)/checks.log; \
	[ $$tests -eq 0 ] && [ $$checked -eq 0 ]

lint: $(TEST_STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

# The site in site/ (`mkdocs serve` shows it as it is edited).
docs: $(TEST_STAMP)
	$(MKDOCS) build --strict

# The sdist, the platform wheel (the compiled kernels inside, manylinux-tagged) and the pure
# wheel, in dist/ (docs/installing.md).
wheels: $(TEST_STAMP)
	$(BIN)/python -m build --outdir dist
	MICROBOT_ARENA_PURE_WHEEL=1 $(BIN)/python -m build --wheel --outdir dist

# The wheels as a user gets them: built, each installed in a clean environment, the main job
# run from another folder (CI runs this after the tests).
wheel-check: $(TEST_STAMP)
	$(BIN)/python tests/packaging/wheel_check.py

bench: $(COMPILED) $(TEST_STAMP)
	$(BIN)/python -m pip install --quiet -e ".[test,cluster,bench]"
	for b in bench/bench_*.py; do $(BIN)/python $$b || exit 1; done

# The robot's firmware (gcc-avr, avr-libc): its header from the config and the protocol
# module, then firmware/build/robot.elf and robot.hex, and its size against the budget; and
# the board model that runs it under simavr (firmware/build/board).
firmware: $(STAMP)
	$(BIN)/python -m hardware.firmware_constants --out firmware/build/config.h
	$(MAKE) -C firmware all board

clean:
	rm -rf $(VENV) runs site dist build .pytest_cache stack/_aot_kernels.*
