"""Rewrite the table of session keys in docs/session.md from the declared schema (``make docs``)."""

from pathlib import Path

from ankle_kin.config import schema_markdown

DOC = Path(__file__).resolve().parents[1] / "docs" / "session.md"
START, END = "<!-- session-keys:start -->", "<!-- session-keys:end -->"

text = DOC.read_text()
head, rest = text.split(START, 1)
_, tail = rest.split(END, 1)
DOC.write_text(f"{head}{START}\n{schema_markdown()}\n{END}{tail}")
print(f"updated the session key table in {DOC}")
