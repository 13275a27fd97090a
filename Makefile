# Sugar workspace. The two front-door commands: `make demo` and `make test`.
.PHONY: setup demo test bench lint clean

setup:
	@bash scripts/setup.sh

demo: setup
	@scripts/env.sh install/ros_sugar_examples/lib/ros_sugar_examples/demo

test: setup
	@bash scripts/test.sh

bench: setup
	@scripts/env.sh python bench/run.py

lint: setup
	@.venv/bin/ruff check src bench
	@scripts/env.sh mypy

clean:
	rm -rf build install log .venv
