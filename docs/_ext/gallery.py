"""A small example gallery for the ctrl_pwa docs (a local Sphinx extension).

Usage in a MyST page::

    ```{gallery}
    tutorials/pwa_basics
    tutorials/case1
    ```

Each line names a document; the gallery shows one card per document with
its title and, as thumbnail, the first figure of that document.  The
tutorials are myst-nb notebooks executed at build time, so the thumbnails
are the figures the code on those pages produced in this very build --
nothing is stored or fetched.  A document without a figure gets a card
without a thumbnail.
"""

from docutils import nodes
from docutils.parsers.rst import Directive


class gallery_node(nodes.General, nodes.Element):
    """Placeholder, replaced by the cards once every document is read."""


class GalleryDirective(Directive):
    has_content = True

    def run(self):
        env = self.state.document.settings.env
        node = gallery_node()
        node["entries"] = []
        for line in self.content:
            name = line.strip()
            if not name:
                continue
            # resolve relative to the current document, like toctree
            docname = name.lstrip("/") if name.startswith("/") else \
                (env.docname.rpartition("/")[0] + "/" + name).lstrip("/")
            node["entries"].append(docname)
            env.note_dependency(env.doc2path(docname))
        return [node]


def _first_image(doctree):
    for img in doctree.findall(nodes.image):
        cand = img.get("candidates", {})
        uri = cand.get("*") or next(iter(cand.values()), None) or \
            img.get("uri")
        if uri:
            return uri
    return None


def _resolve(app, doctree, fromdoc):
    env = app.env
    for node in list(doctree.findall(gallery_node)):
        grid = nodes.container(classes=["ctrl-pwa-gallery"])
        for docname in node["entries"]:
            if docname not in env.all_docs:
                raise ValueError(f"gallery: no document {docname!r} "
                                 f"(in {fromdoc})")
            title = env.titles[docname].astext()
            ref = nodes.reference(
                "", "", internal=True,
                refuri=app.builder.get_relative_uri(fromdoc, docname),
                classes=["ctrl-pwa-gallery-card"])
            uri = _first_image(env.get_doctree(docname))
            if uri is not None and uri in env.images:
                img = nodes.image(uri=uri, candidates={"*": uri},
                                  alt=f"figure from {title}",
                                  classes=["ctrl-pwa-gallery-thumb"])
                ref += img
            else:
                ref += nodes.inline("", "(code, no figure)",
                                    classes=["ctrl-pwa-gallery-nofig"])
            ref += nodes.inline("", title,
                                classes=["ctrl-pwa-gallery-title"])
            # a reference directly in a container may hold only an image
            # (docutils), so the card's link sits in a paragraph
            grid += nodes.paragraph("", "", ref,
                                    classes=["ctrl-pwa-gallery-cell"])
        node.replace_self(grid)


def setup(app):
    app.add_node(gallery_node)
    app.add_directive("gallery", GalleryDirective)
    app.connect("doctree-resolved", _resolve)
    return {"version": "1", "parallel_read_safe": True,
            "parallel_write_safe": True}
