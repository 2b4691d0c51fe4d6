"""The command pages (Markdown), installed as the package trubal.pages: see pyproject.toml."""
