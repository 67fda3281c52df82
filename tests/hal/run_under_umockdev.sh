#!/bin/sh
# Launcher of the umockdev tests: umockdev-wrapper preloads umockdev into the test process.
# Its preload library then comes before a sanitizer runtime in the load order, which ASan
# must be told is intended.
ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}verify_asan_link_order=0" exec umockdev-wrapper "$@"
