"""SUMO's command line for the runner: our options, the user's extra arguments, the module.

- :data:`BASE_OPTIONS`: the options the coupling relies on.
- :func:`check_user_args`: refuse, before anything runs, SUMO arguments given after ``--``
  that the runner cannot honour (shared by ``erpf-sumo run`` and ``erpf-sumo sweep``).
- :func:`merge_options`: our (option, value) pairs plus the user's extra arguments.
- :func:`sumo_module`, :func:`gui_binary`, :func:`check_display`, :func:`close`: libsumo or,
  with ``--gui``, traci driving sumo-gui.

What the runner does with each SUMO argument after ``--``:

========================================  =============================================
argument                                  handling
========================================  =============================================
``--seed``, ``--random``                  refused: erpf-sumo's ``--seed`` seeds SUMO and
                                          the HDV random accelerations together
``-c``, ``--configuration-file``,         refused: the config is CONFIG, the runner
``--remote-port``                         drives SUMO itself
``--begin``, ``--end``                    refused: the runner's loop ends at erpf-sumo's
                                          ``--end`` (the config's ``<end>`` otherwise) and
                                          starts at the config's ``<begin>``
``-r``, ``--route-files``, ``-n``,        refused: the runner reads the ego's params and
``--net-file``                            depart from the config's route files and builds
                                          the road frame from its net; set them in the
                                          .sumocfg (``--additional-files``: honoured, the
                                          runner reads none)
``--collision.action`` other than         refused: a SUMO that removes or teleports a
warn or none                              struck vehicle would hide it from our own
                                          collision check (none: honoured, only
                                          ``sumo_collisions`` is then 0)
an option of SUMO's that takes a value,   refused (SUMO would take ``true`` as the value,
given without one                         e.g. write ``--fcd-output`` to a file ``true``)
an option SUMO does not have              refused, naming it
``--step-length``, ``--lateral-resolution``,  honoured (the runner reads the step length
``--collision.mingap-factor`` and every   back from SUMO); the user's value replaces ours
other option
========================================  =============================================
"""

from __future__ import annotations

import functools
import os
import socket
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from erpf_sumo.errors import UserError

# SUMO options the coupling relies on; a user's extra arguments come after them.
BASE_OPTIONS: tuple[str, ...] = (
    "--collision.action", "warn",
    "--collision.mingap-factor", "0",
    "--no-step-log", "true",
    "--duration-log.disable", "true",
)
GUI_OPTIONS: tuple[str, ...] = ("--start", "true", "--quit-on-end", "true")
# Files the runner reads itself from the config (SUMO would load the ones after --): option ->
# what the runner reads from them.
_CONFIG_ONLY = {
    "route-files": "the ego's <param>s and depart",
    "net-file": "the road frame's network",
}
_BOOL_WORDS = frozenset({"true", "false", "on", "off", "yes", "no", "1", "0", "x", "-"})
_DISPLAY_TIMEOUT = 2.0  # [s] to reach the X server before --gui gives up


def _sumo_binary() -> str:
    import shutil

    found = shutil.which("sumo")
    if found:
        return found
    import sumo  # eclipse-sumo wheel

    return str(Path(sumo.SUMO_HOME) / "bin" / "sumo")


@functools.lru_cache(maxsize=1)
def sumo_option_types() -> dict[str, str]:
    """Every option name (synonyms included) of the installed SUMO -> its canonical name
    and type, as ``{name: "canonical TYPE"}`` read from ``sumo --save-template``."""
    with tempfile.TemporaryDirectory(prefix="erpf_sumo_tmpl_") as tmp:
        path = Path(tmp) / "template.xml"
        try:
            subprocess.run([_sumo_binary(), "--save-template", str(path)], check=True,
                           capture_output=True, timeout=60)
            root = ET.parse(path).getroot()
        except (OSError, subprocess.SubprocessError, ET.ParseError) as exc:
            raise UserError(f"cannot list SUMO's options (sumo --save-template failed: "
                            f"{exc}); check the SUMO installation") from None
    types: dict[str, str] = {}
    for section in root:
        for opt in section:
            entry = f"{opt.tag} {opt.get('type', 'STR')}"
            types[opt.tag] = entry
            for syn in (opt.get("synonymes") or "").split():
                types.setdefault(syn, entry)
    return types


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def parse_user_args(args: Sequence[str]) -> list[tuple[str, str | None]]:
    """SUMO arguments -> ``[(canonical option name, value or None for a bare flag)]``.

    Raises UserError for a stray value, an unknown option or an option that needs a value
    and has none.
    """
    if not args:  # the usual run: no need to ask SUMO for its option table (a subprocess)
        return []
    types = sumo_option_types()
    out: list[tuple[str, str | None]] = []
    args = list(args)
    i = 0
    while i < len(args):
        arg = args[i]
        if not arg.startswith("-") or arg in ("-", "--") or _is_number(arg):
            raise UserError(f"SUMO argument {arg!r} after -- is not an option; give SUMO "
                            "options as --NAME VALUE (e.g. -- --fcd-output fcd.xml)")
        name, eq, value = arg.lstrip("-").partition("=")
        if name not in types:
            raise UserError(f"SUMO has no option {arg.split('=', 1)[0]!r} (after --); see "
                            "`sumo --help` for its options")
        canon, kind = types[name].split(" ", 1)
        i += 1
        nxt = args[i] if i < len(args) else None
        nxt_is_option = nxt is not None and nxt.startswith("-") and \
            nxt.lstrip("-").partition("=")[0] in types
        if eq:
            val: str | None = value
        elif kind == "BOOL":
            val = None
            if nxt is not None and nxt.lower() in _BOOL_WORDS:
                val, i = nxt, i + 1
        elif nxt is not None and not nxt_is_option:
            val, i = nxt, i + 1
        else:
            val = None
        if kind != "BOOL" and not val:
            raise UserError(f"SUMO option {arg.split('=', 1)[0]} after -- needs a value "
                            f"({kind}), e.g. -- {arg.split('=', 1)[0]} VALUE")
        out.append((canon, val))
    return out


def check_user_args(args: Sequence[str]) -> None:
    """Refuse SUMO arguments (those after ``--``) that the runner cannot honour.

    See the module docstring for the table of what is refused and what is honoured.

    Raises
    ------
    UserError
        One line naming the argument and what to use instead.
    """
    for name, value in parse_user_args(args):
        if name in ("seed", "random"):
            raise UserError("set the seed with erpf-sumo's --seed N (it seeds SUMO and the HDV "
                            "random accelerations together), not with a SUMO argument after --")
        if name in ("configuration-file", "remote-port"):
            raise UserError(f"the SUMO argument --{name} after -- conflicts with the runner; "
                            "give the config as CONFIG instead")
        if name in _CONFIG_ONLY:
            raise UserError(f"the SUMO argument --{name} after -- is not supported: the runner "
                            f"reads {_CONFIG_ONLY[name]} from the config's <{name}>; set "
                            f"<{name}> in the .sumocfg instead")
        if name == "end":
            raise UserError("the SUMO argument --end after -- would be ignored: the run ends "
                            "at erpf-sumo's --end SECONDS (give it before --)")
        if name == "begin":
            raise UserError("the SUMO argument --begin after -- is not supported: the run "
                            "starts at the config's <begin>; change it there")
        if name == "collision.action" and (value or "").strip() not in ("warn", "none"):
            raise UserError(f"--collision.action {value} after --: SUMO would take the struck "
                            "vehicle away before the runner's own collision check sees it; use "
                            "warn (the default) or none (SUMO's own count off)")


def merge_options(ours: Sequence[str], extra: Sequence[str]) -> list[str]:
    """Our (option, value) pairs, minus those the user's extra SUMO arguments set, then
    the extra arguments (SUMO refuses an option given twice).

    ``extra`` is checked with :func:`check_user_args` first.
    """
    if not extra:
        return list(ours)
    check_user_args(extra)
    given = {name for name, _ in parse_user_args(extra)}
    types = sumo_option_types()
    out: list[str] = []
    for i in range(0, len(ours), 2):
        if types.get(ours[i].lstrip("-"), ours[i]).split(" ", 1)[0] not in given:
            out += [ours[i], ours[i + 1]]
    return [*out, *extra]


def user_option(extra: Sequence[str], name: str) -> str | None:
    """The value the user's SUMO arguments give option ``name`` (canonical), or None."""
    found = None
    for canon, value in parse_user_args(extra):
        if canon == name:
            found = value
    return found


def check_display(timeout: float = _DISPLAY_TIMEOUT) -> None:
    """Refuse ``--gui`` when no X display answers (sumo-gui would fail and traci retry for a
    minute): connect to ``$DISPLAY``'s socket within ``timeout`` seconds."""
    display = os.environ.get("DISPLAY", "")
    if not display:
        raise UserError("--gui needs a graphical display, and DISPLAY is not set here; "
                        "run without --gui (add `-- --fcd-output fcd.xml` to record "
                        "trajectories) or run on a machine with a display")
    host, _, rest = display.rpartition(":")
    number = rest.split(".", 1)[0]
    if not number.isdigit():
        raise UserError(f"--gui: DISPLAY={display!r} is not a display name (HOST:N or :N); "
                        "fix DISPLAY or run without --gui")
    try:
        if host in ("", "unix") or host.startswith("/"):
            sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            sock.settimeout(timeout)
            path = f"{host}:{rest}" if host.startswith("/") else f"/tmp/.X11-unix/X{number}"
            sock.connect(path)
        else:
            sock = socket.create_connection((host, 6000 + int(number)), timeout=timeout)
        sock.close()
    except OSError as exc:
        raise UserError(f"--gui: the display DISPLAY={display!r} does not answer ({exc}); "
                        "start an X server or fix DISPLAY, or run without --gui") from None


def sumo_module(gui: bool) -> Any:
    """libsumo, or traci when ``gui`` (after checking that sumo-gui is installed; the display
    is checked by :func:`check_display`)."""
    if not gui:
        import libsumo

        return libsumo
    import shutil

    import traci

    if shutil.which("sumo-gui") is None:
        try:
            import sumo  # eclipse-sumo wheel

            gui_bin = Path(sumo.SUMO_HOME) / "bin" / "sumo-gui"
        except ImportError:
            gui_bin = None
        if gui_bin is None or not gui_bin.exists():
            raise UserError("--gui needs sumo-gui, which is not installed here; "
                            "install eclipse-sumo with its GUI or run without --gui")
    return traci


def gui_binary() -> str:
    """The sumo-gui program to start."""
    import shutil

    found = shutil.which("sumo-gui")
    if found:
        return found
    import sumo

    return str(Path(sumo.SUMO_HOME) / "bin" / "sumo-gui")


_GENERIC_START_ERRORS = ("", "Process Error")  # libsumo's text when SUMO printed the cause


@contextmanager
def stderr_to(path: Path | None) -> Iterator[None]:
    """File descriptor 2 (where SUMO's C++ code prints) redirected into ``path`` for the
    block, then restored; nothing redirected when ``path`` is None or fd 2 is closed."""
    if path is None:
        yield
        return
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        with open(path, "wb") as sink:
            os.dup2(sink.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def first_error(text: str) -> str:
    """SUMO's first ``Error:`` message in ``text`` with its indented continuation lines
    (`` In file '...'``, `` At line/column 2/1.``) joined into one line; "" if none."""
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("Error:"):
            parts = [line.removeprefix("Error:").strip()]
            for more in lines[i + 1:]:
                if not more.startswith(" ") or not more.strip():
                    break
                parts.append(more.strip())
            return "; ".join(p.rstrip(".;") for p in parts if p)
    return ""


def start(tc: Any, cmd: Sequence[str], config: Path, capture: Path | None) -> None:
    """``tc.start(cmd)`` for ``config``, with what SUMO prints on stderr captured in
    ``capture`` (libsumo only, None with --gui: a sumo-gui process would inherit the
    redirection) and passed on to stderr when SUMO loads; a refusal is a one-line
    :class:`UserError` carrying SUMO's own message.

    Raises
    ------
    UserError
        ``SUMO could not load CONFIG: MESSAGE``, MESSAGE being libsumo's exception text or,
        when that is only "Process Error", the first error SUMO printed.
    """
    try:
        with stderr_to(capture):
            tc.start(list(cmd))
    except (tc.TraCIException, tc.FatalTraCIError) as exc:
        close(tc)
        printed = _read_capture(capture)
        msg = str(exc).strip()
        if msg in _GENERIC_START_ERRORS:
            said = first_error(printed)
            if said:
                msg = said
            else:
                _pass_on(printed)
                msg = f"{msg or 'no message'} (SUMO's own message, if any, is on the lines above)"
        raise UserError(f"SUMO could not load {config}: {msg.replace(chr(10), ';')}") from None
    _pass_on(_read_capture(capture))


def _read_capture(capture: Path | None) -> str:
    if capture is None or not capture.is_file():
        return ""
    return capture.read_text(errors="replace")


def _pass_on(text: str) -> None:
    """What SUMO printed while loading, to the real stderr (fd 2, where it was going)."""
    if text:
        try:
            os.write(2, text.encode())
        except OSError:
            pass


def close(tc: Any) -> None:
    """Close the simulation if one is running (idempotent)."""
    try:
        if getattr(tc, "isLoaded", None) is None or tc.isLoaded():
            tc.close()
    except Exception:  # noqa: BLE001 - closing must never mask the original error
        pass


__all__ = ["BASE_OPTIONS", "GUI_OPTIONS", "check_display", "check_user_args", "close",
           "first_error", "gui_binary", "merge_options", "parse_user_args", "start",
           "stderr_to", "sumo_module", "sumo_option_types", "user_option"]



def warnings_in(error_log: Path | None) -> list[str]:
    """The warning lines of SUMO's ``--error-log`` (written when SUMO closes); [] if none."""
    if error_log is None or not Path(error_log).is_file():
        return []
    text = Path(error_log).read_text(errors="replace")
    return [ln.strip() for ln in text.splitlines() if ln.startswith("Warning:")]
