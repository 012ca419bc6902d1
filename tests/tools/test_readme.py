"""The README's "What is where" names every package folder and every module of the tree."""
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_what_is_where_names_every_package_folder_and_module():
    readme = ROOT.joinpath("README.md").read_text()
    table = readme[readme.index("## What is where"):readme.index("## The bus")]
    missing = []
    for top in ("bus", "flightsw", "plant", "tools"):
        for py in sorted(ROOT.joinpath(top).rglob("*.py")):
            rel = py.relative_to(ROOT)
            if py.name == "__init__.py":
                folder = f"`{rel.parent.as_posix()}/`"
                if folder not in table:
                    missing.append(folder)
            elif f"`{py.name}`" not in table:
                missing.append(rel.as_posix())
    assert not missing, f"README 'What is where' does not name: {', '.join(missing)}"
