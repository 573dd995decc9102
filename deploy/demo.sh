#!/usr/bin/env bash
# README command 1: install what is missing, build Release into build/, run the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
deploy/build.sh
exec deploy/figures.sh "$@"
