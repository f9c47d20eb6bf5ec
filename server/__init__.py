"""motiontune server: FastAPI app, job runner, SQLite store, viser viewer and the CLI."""
