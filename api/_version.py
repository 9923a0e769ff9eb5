"""The one source of slumplab's version (read by pyproject.toml and by the run cache), and
the versions of the packages whose numbers a result depends on."""

__version__ = "0.2.0"

#: The packages whose versions a result records, besides slumplab itself.
RECORDED_PACKAGES = ("numba", "numpy")


def software_versions() -> dict:
    """The versions of slumplab and of the packages in :data:`RECORDED_PACKAGES`.

    Returns
    -------
    dict of str to str or None
        ``{"slumplab": ..., "numba": ..., "numpy": ...}``, read from the installed
        distributions (None for one that is not installed).
    """
    from importlib import metadata

    out = {"slumplab": __version__}
    for name in RECORDED_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out
