"""Ascension Flock of Birds: record codec, stream parser, commands, pyserial driver, emulator."""
