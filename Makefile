# The two set-up commands of the README.
.PHONY: run test

# Opens the workbench on the demo project and the virtual rig.
run:
	./scripts/install-system-packages
	cargo run --release

# Runs every test: pipeline, CLI, project files and the headless GUI
# snapshot tests (software-rendered).
test:
	./scripts/install-system-packages
	mkdir -p -m 0700 /tmp/poselab-xdg
	XDG_RUNTIME_DIR=/tmp/poselab-xdg cargo test --all-features
