# The two commands of README.md:
#   make run    set everything up and run the main job (make run ARGS="--namespace venus/pitch1"
#               runs a second one beside it)
#   make test   set everything up and run every test
.PHONY: setup run test test-python firmware bench clean

setup:
	@bash scripts/bootstrap.sh

firmware: setup
	$(MAKE) -C firmware all

run: setup
	@$(MAKE) -s -C firmware avr simavr host
	@bash scripts/run.sh $(ARGS)

test: setup
	$(MAKE) -C firmware all
	$(MAKE) -C firmware test
	.venv/bin/python -m pytest -q

test-python: setup
	.venv/bin/python -m pytest -q

bench: setup
	for b in bench/*.py; do .venv/bin/python $$b || exit 1; done

clean:
	$(MAKE) -C firmware clean
