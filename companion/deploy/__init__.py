"""Companion-computer deployment bundles: fleet file -> systemd units, router configs, venv."""
