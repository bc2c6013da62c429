"""The service's multipart uploads, parsed as they stream in: the log straight into its blob.

Starlette's ``request.form()`` spools every file part to a temporary file
(in ``/tmp``, which may be memory) and the store then copies it into its
blob: two writes of every upload, and a temporary file as large as the cap.
:func:`read_form` feeds the body to python-multipart's streaming parser
instead and writes the ``log`` part, as it arrives, into the store's blob
writer, which hashes it on the way and stops at the cap; the small parts
(fields, and platform or cueing TOMLs) are kept in memory up to their own
cap. Nothing a client sends names a file.
"""

from dataclasses import dataclass

from fastapi import HTTPException, Request
from python_multipart.exceptions import MultipartParseError
from python_multipart.multipart import MultipartParser, parse_options_header

from auditor.serve.store import JobStore, LogWriter, UploadTooLarge


@dataclass(frozen=True)
class StoredLog:
    """The ``log`` part, stored: its client's name (a label), SHA-256 and size in bytes."""

    filename: str
    sha256: str
    size: int


@dataclass(frozen=True)
class SmallFile:
    """A small file part (a platform or cueing TOML), in memory."""

    filename: str
    data: bytes


async def read_form(request: Request, store: JobStore, *, fields: tuple, max_part_bytes: int) -> dict:
    """The multipart form of ``request``: field name -> str, :class:`SmallFile` or :class:`StoredLog`.

    Only the names in ``fields`` are taken (400 for another); the file part
    ``log`` goes to the store (413 over its cap), every other part is at most
    ``max_part_bytes`` (400). An empty file input (a browser's form with no
    file chosen) is left out.
    """
    kind, options = parse_options_header(request.headers.get("content-type", ""))
    if kind != b"multipart/form-data" or b"boundary" not in options:
        raise HTTPException(400, "the upload must be multipart/form-data (a `log` file field and form fields)")
    reader = _FormReader(store, fields, max_part_bytes)
    parser = MultipartParser(options[b"boundary"], reader.callbacks())  # type: ignore[arg-type]
    try:
        async for chunk in request.stream():
            parser.write(chunk)
        parser.finalize()
    except UploadTooLarge as e:
        raise HTTPException(413, str(e)) from None
    except MultipartParseError as e:
        raise HTTPException(400, f"the upload is not a valid multipart form ({e})") from None
    finally:
        reader.abort()
    return reader.form


class _FormReader:
    """python-multipart's callbacks for one form (see :func:`read_form`)."""

    def __init__(self, store: JobStore, fields: tuple, max_part_bytes: int):
        self.store, self.fields, self.max_part_bytes = store, fields, max_part_bytes
        self.form: dict = {}
        self.headers: list[tuple[bytes, bytes]] = []
        self.field, self.value = bytearray(), bytearray()
        self.name = ""
        self.filename: str | None = None
        self.writer: LogWriter | None = None
        self.data = bytearray()

    def callbacks(self) -> dict:
        return {f"on_{n}": getattr(self, n) for n in ("part_begin", "header_field", "header_value", "header_end",
                                                       "headers_finished", "part_data", "part_end")}  # fmt: skip

    def part_begin(self):
        self.headers.clear()
        self.data = bytearray()

    def header_field(self, data, start, end):
        self.field.extend(data[start:end])

    def header_value(self, data, start, end):
        self.value.extend(data[start:end])

    def header_end(self):
        self.headers.append((bytes(self.field).lower(), bytes(self.value)))
        self.field.clear()
        self.value.clear()

    def headers_finished(self):
        _, params = parse_options_header(dict(self.headers).get(b"content-disposition", b""))
        self.name = params.get(b"name", b"").decode("utf-8", "replace")
        if self.name not in self.fields:
            raise HTTPException(400, f"unknown form field {self.name!r} (known: {', '.join(self.fields)})")
        if self.name in self.form:
            raise HTTPException(400, f"the form field {self.name!r} is given twice")
        filename = params.get(b"filename")
        self.filename = None if filename is None else filename.decode("utf-8", "replace")
        if self.name == "log" and self.filename is not None:
            self.writer = self.store.log_writer()

    def part_data(self, data, start, end):
        if self.writer is not None:
            self.writer.write(data[start:end])
            return
        self.data.extend(data[start:end])
        if len(self.data) > self.max_part_bytes:
            raise HTTPException(400, f"the form field {self.name!r} is over {self.max_part_bytes} bytes")

    def part_end(self):
        if self.writer is not None:
            sha, size = self.writer.commit()
            self.writer = None
            self.form[self.name] = StoredLog(self.filename or "log", sha, size)
        elif self.filename is None:
            self.form[self.name] = self.data.decode("utf-8", "replace")
        elif self.filename or self.data:  # a browser sends an empty, nameless part for no file chosen
            self.form[self.name] = SmallFile(self.filename, bytes(self.data))

    def abort(self):
        """The body ended (or failed) inside the log part: nothing of it is kept."""
        if self.writer is not None:
            self.writer.abort()
            self.writer = None
