"""Rewrite the README's table of session keys from the declared schema (``make docs``)."""

from pathlib import Path

from ankle_kin.config import schema_markdown

README = Path(__file__).resolve().parents[1] / "README.md"
START, END = "<!-- session-keys:start -->", "<!-- session-keys:end -->"

text = README.read_text()
head, rest = text.split(START, 1)
_, tail = rest.split(END, 1)
README.write_text(f"{head}{START}\n{schema_markdown()}\n{END}{tail}")
print(f"updated the session key table in {README}")
