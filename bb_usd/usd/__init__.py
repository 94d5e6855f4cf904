"""USD authoring and reading: schema registration, stage writing, validation."""
