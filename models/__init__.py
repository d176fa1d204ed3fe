"""``bgcrane.data``: the shipped model files, edited here and installed as package data
(``pyproject.toml`` maps the package onto this folder; ``bgcrane.paths`` finds it)."""
