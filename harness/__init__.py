"""Headless harness: replays strokes/ sessions, renders them and compares with reference_images/."""
