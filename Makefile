# Sugar workspace. The two front-door commands: `make demo` and `make test`.
# PYTHON=/path/to/python3.12 picks the venv's interpreter; SUGAR_ENV=3.12 gives it a workspace of
# its own (.venv-3.12, build-3.12, install-3.12, log-3.12: see scripts/paths.sh).
.PHONY: setup demo test bench lint clean

SUFFIX := $(if $(SUGAR_ENV),-$(SUGAR_ENV))

setup:
	@bash scripts/setup.sh

demo: setup
	@scripts/env.sh install$(SUFFIX)/ros_sugar_examples/lib/ros_sugar_examples/demo

test: setup
	@bash scripts/test.sh

bench: setup
	@scripts/env.sh python bench/run.py

lint: setup
	@bash scripts/lint.sh

clean:
	rm -rf build install log .venv build-* install-* log-* .venv-*
