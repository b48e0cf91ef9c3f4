# Lint, format, type-check, test and build the documentation, as Stable-Baselines3's Makefile has them.
LINT_PATHS = sb3_skewfit/ tests/ benchmarks/ tools/

.PHONY: lint format check-codestyle type test doc commit-checks

lint:
	# stop the build on syntax errors and undefined names, then the full rule set
	ruff check ${LINT_PATHS} --select=E9,F63,F7,F82 --output-format=full
	ruff check ${LINT_PATHS}
	python tools/import_graph.py

format:
	ruff check ${LINT_PATHS} --select I --fix
	black ${LINT_PATHS}

check-codestyle:
	black --check ${LINT_PATHS}

type:
	mypy sb3_skewfit

test:
	MUJOCO_GL=egl python -m pytest tests -q

# The site in docs/_build/html; any warning fails it. The notebooks are executed into it with their
# small budget (pip install ".[docs]").
doc:
	SB3_SKEWFIT_NOTEBOOK_BUDGET=small MUJOCO_GL=egl sphinx-build -W --keep-going -b html docs docs/_build/html

commit-checks: format type lint
