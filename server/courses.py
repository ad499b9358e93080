"""The courses the service offers: shipped ones, valid files in the configured folders, and
files named on the command line. One resolver for every command and the API.

- `CourseCatalog.get(name)`: a course by name (the REST API uses only this: it never opens a
  path a caller gives). Shipped names come first; a folder file whose course name is already
  taken is left out (and logged), so a name always means one file.
- `CourseCatalog.resolve(name_or_path)`: for the CLI: a name as above, or a course file path
  (validated; then offered under its name for this run via `with_course_files`).
- `CourseCatalog.store(text)`: an uploaded course, validated and written into the first
  folder as `NAME.toml` (409 on a name clash, 422 naming the field, 413 when too big).
- `CourseCatalog.delete(name)`: removes a course file from the first (upload) folder; shipped
  courses, configured single files and other folders' files are refused (409).

An invalid file in a folder is skipped (and logged once); asking for it by name (its file
name, or the name it declares) is a 404 that says what is wrong with it.

Files are read when asked and remembered by (path, size, mtime), so a folder is rescanned
cheaply and a file dropped into it is offered at once. A file over MAX_FILE_BYTES is not read
at all (it is an invalid file like any other): the work a folder costs stays bounded.
"""

from __future__ import annotations

import functools
import logging
import os
import re
import tempfile
import threading
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from robot_driver.sim.course import (
    CourseError,
    CourseFile,
    course_names,
    load_course_file,
    parse_course,
)
from server.errors import BadRequestError, ConflictError, NotFoundError, PayloadTooLargeError
from server.settings import Settings

log = logging.getLogger(__name__)
#: a course within every limit is well under 100 KB; uploads stop at 256 KiB by default
MAX_FILE_BYTES = 1024 * 1024


@dataclass(frozen=True, slots=True)
class CourseEntry:
    """One offered course: its validated file and where it comes from."""

    name: str
    spec: CourseFile
    #: what `load_course` / `SimRobot` take: the shipped name, or the file's path
    source: str | Path
    kind: str  # "shipped", "folder" or "file"

    def info(self) -> dict[str, Any]:
        origin = self.spec.origin
        return {
            "name": self.name,
            "title": self.spec.title or self.name,
            "description": self.spec.description,
            "setting": self.spec.setting,
            "source": self.kind,
            "origin": origin.model_dump() if origin is not None else {"kind": "hand-written"},
            "witness": self.spec.witness.model_dump() if self.spec.witness else None,
        }


#: path -> (size, mtime, what it held): one version per file, at most MAX_CACHED files (the
#: least recently read go first), so uploading and deleting courses does not grow it
_cache: OrderedDict[str, tuple[int, int, CourseFile | CourseError]] = OrderedDict()
MAX_CACHED = 1024
#: course files named on this process's command line: offered by every catalog of the process
#: (e.g. to an eval's plots, which read courses by name); worker processes get them through
#: their settings (`with_course_files`).
_cli_files: list[Path] = []
_cache_lock = threading.Lock()


@functools.cache
def _shipped(name: str) -> CourseFile:
    return load_course_file(name)


def _read(path: Path) -> CourseFile | CourseError:
    """The validated course in `path`, or why it is not one (cached by size and mtime)."""
    try:
        stat = path.stat()
    except OSError as exc:
        return CourseError(str(exc))
    where, version = str(path.resolve()), (stat.st_size, stat.st_mtime_ns)
    with _cache_lock:
        held = _cache.get(where)
        if held is not None and held[:2] == version:
            _cache.move_to_end(where)
            return held[2]
    result: CourseFile | CourseError
    if stat.st_size > MAX_FILE_BYTES:
        result = CourseError(
            f"{path}: {stat.st_size} bytes; a course file may have at most {MAX_FILE_BYTES}"
        )
    else:
        try:
            result = load_course_file(path)
        except (CourseError, OSError, UnicodeDecodeError) as exc:
            result = exc if isinstance(exc, CourseError) else CourseError(f"{path}: {exc}")
    with _cache_lock:
        _cache[where] = (*version, result)
        _cache.move_to_end(where)
        while len(_cache) > MAX_CACHED:
            _cache.popitem(last=False)
    return result


_warned: set[tuple[str, str]] = set()


def _warn_once(path: Path, message: str) -> None:
    """Log a skipped folder file once, not at every listing."""
    key = (str(path), message)
    if key not in _warned:
        _warned.add(key)
        log.warning("%s", message)


class CourseCatalog:
    """Shipped courses + the courses in `folders` + single `files`."""

    def __init__(self, folders: list[Path], files: list[Path] | None = None) -> None:
        self.folders = folders
        self.files = files or []

    @classmethod
    def from_settings(cls, settings: Settings) -> CourseCatalog:
        c = settings.courses
        folders = c.folders if c.folders is not None else [settings.data_dir / "courses"]
        files = list(c.files) + [p for p in _cli_files if p not in c.files]
        return cls(list(folders), files)

    @property
    def upload_folder(self) -> Path:
        if not self.folders:
            raise BadRequestError("no course folder is configured (courses.folders)", field="body")
        return self.folders[0]

    def entries(self) -> dict[str, CourseEntry]:
        """Every offered course by name, shipped first, then files, then folders in order."""
        out = {name: CourseEntry(name, _shipped(name), name, "shipped") for name in course_names()}
        candidates = [(p, "file") for p in self.files] + [
            (p, "folder") for folder in self.folders for p in sorted(folder.glob("*.toml"))
        ]
        for path, kind in candidates:
            spec = _read(path)
            if isinstance(spec, CourseError):
                if kind == "file":
                    raise BadRequestError(str(spec), field="course")
                _warn_once(path, f"course folder: skipping {path}: {spec}")
                continue
            if spec.name in out:
                if out[spec.name].source != path:
                    taken = out[spec.name].source
                    _warn_once(path, f"course {spec.name!r} in {path}: taken by {taken}; skipped")
                continue
            out[spec.name] = CourseEntry(spec.name, spec, path, kind)
        return out

    def names(self) -> list[str]:
        return list(self.entries())

    def get(self, name: str) -> CourseEntry:
        entries = self.entries()
        if name not in entries:
            broken = self._invalid(name, self.folders)
            if broken is not None:
                path, error = broken
                raise NotFoundError(f"course {name!r} is not offered: {_reason(path, error)}")
            raise NotFoundError(f"no course {name!r}; choose one of {list(entries)}")
        return entries[name]

    def _invalid(self, name: str, folders: list[Path]) -> tuple[Path, CourseError] | None:
        """A file in `folders` that is not a valid course and is called `name` (NAME.toml, or
        `name = "NAME"` inside), with what is wrong with it."""
        for folder in folders:
            for path in sorted(folder.glob("*.toml")):
                error = _read(path)
                if isinstance(error, CourseError) and name in (path.stem, _declared(path)):
                    return path, error
        return None

    def resolve(self, name_or_path: str | Path) -> CourseEntry:
        """A course by name, or a course file by path (CLI only; never for API input)."""
        entries = self.entries()
        if isinstance(name_or_path, str) and name_or_path in entries:
            return entries[name_or_path]
        path = Path(name_or_path)
        if not path.is_file():
            raise BadRequestError(
                f"course {str(name_or_path)!r} is neither a course name {list(entries)} nor a file",
                field="course",
            )
        spec = _read(path)
        if isinstance(spec, CourseError):
            raise BadRequestError(str(spec), field="course")
        taken = entries.get(spec.name)
        if taken is not None and Path(taken.source).resolve() != path.resolve():
            if taken.spec != spec:
                raise ConflictError(
                    f"{path}: course name {spec.name!r} is taken by {taken.source}; rename it"
                )
            return taken
        return CourseEntry(spec.name, spec, path.resolve(), "file")

    def store(self, text: str, max_bytes: int) -> CourseEntry:
        """Validate an uploaded course file and write it as FOLDER/NAME.toml."""
        if len(text.encode("utf-8")) > max_bytes:
            raise PayloadTooLargeError(f"course file over {max_bytes} bytes")
        try:
            spec = parse_course(text)
        except CourseError as exc:
            raise BadRequestError(str(exc), field=exc.field or "body") from exc
        if spec.name in self.entries():
            raise ConflictError(f"a course named {spec.name!r} exists already")
        folder = self.upload_folder
        folder.mkdir(parents=True, exist_ok=True)
        target = folder / f"{spec.name}.toml"
        with tempfile.NamedTemporaryFile(
            "w", encoding="utf-8", dir=folder, suffix=".part", delete=False
        ) as out:
            out.write(text)
        try:
            os.link(out.name, target)  # fails if the file exists: never an overwrite
        except FileExistsError as exc:
            raise ConflictError(f"{target.name} exists in the course folder already") from exc
        finally:
            os.unlink(out.name)
        log.info("course %r uploaded to %s", spec.name, target)
        return CourseEntry(spec.name, spec, target, "folder")

    def delete(self, name: str) -> Path:
        """Remove the course file called `name` from the upload folder: a valid course of that
        name, or else an invalid file there called so. What vlmpc ships, the configured
        single files and other folders' files stay (ConflictError); unknown: NotFoundError."""
        entry = self.entries().get(name)
        if entry is not None:
            where = {
                "shipped": "ships with vlmpc",
                "file": "is a single course file of the settings or the command line",
            }.get(entry.kind)
            path = Path(entry.source)
            if where is None and path.parent.resolve() != self.folders[0].resolve():
                where = "is in a course folder other than the upload folder"
            if where is not None:
                raise ConflictError(f"course {name!r} {where}: it cannot be deleted here")
        else:
            broken = self._invalid(name, self.folders[:1])
            if broken is None:
                raise NotFoundError(f"no course {name!r} in the course folder")
            path = broken[0]
        try:
            path.unlink()
        except FileNotFoundError as exc:
            raise NotFoundError(f"no course {name!r} in the course folder") from exc
        finally:
            with _cache_lock:
                _cache.pop(str(path.resolve()), None)
        log.info("course %r deleted: %s", name, path)
        return path


def _reason(path: Path, error: CourseError) -> str:
    """What is wrong with a folder file, naming the file but not the folder it is in."""
    message = str(error)
    prefix = f"{path}: "
    return f"{path.name}: {message.removeprefix(prefix)}"


_NAME_LINE = re.compile(r"""\s*name\s*=\s*["']([a-z0-9][a-z0-9-]*)["']""")


def _declared(path: Path) -> str | None:
    """The name a course file that does not load gives itself (a top-level `name = "…"`)."""
    try:
        with path.open(encoding="utf-8", errors="replace") as lines:
            for line in lines:
                if line.lstrip().startswith("["):
                    return None  # past the top-level keys
                found = _NAME_LINE.match(line)
                if found:
                    return found.group(1)
    except OSError:
        return None
    return None


def with_course_files(settings: Settings, files: list[Path]) -> Settings:
    """The settings with more single course files offered (CLI: `--course my.toml`)."""
    if not files:
        return settings
    known = list(settings.courses.files)
    extra = [p.resolve() for p in files if p.resolve() not in known]
    _cli_files.extend(p for p in extra if p not in _cli_files)
    courses = settings.courses.model_copy(update={"files": known + extra})
    return settings.model_copy(update={"courses": courses})


def resolve_cli_courses(settings: Settings, values: list[str]) -> tuple[Settings, list[str]]:
    """CLI course arguments (names or paths) -> settings that offer them, and their names."""
    catalog = CourseCatalog.from_settings(settings)
    entries = [catalog.resolve(v) for v in values]
    files = [Path(e.source) for e in entries if e.kind == "file"]
    return with_course_files(settings, files), [e.name for e in entries]
