"""A PNG of the MLflow UI's run comparison view, taken with headless Chromium from a real `mlflow server`.

    python -m carmkin.reporting.screenshot --store sqlite:///mlflow.db --out reports/mlflow_compare.png

Starts `mlflow server` on a free localhost port, picks the `evaluate` runs of one DoF and
direction (every family), opens `#/compare-runs` for them in Chromium (`/usr/bin/chromium`,
Debian's package) and saves the page. Used for the docs' screenshot (`make screenshot`).
The MLflow Assistant's panel, which opens by itself on a first visit, is kept closed: a page served
first on the same address stores the UI's own settings for it in the browser profile.
"""

from __future__ import annotations

import argparse
import http.server
import json
import shutil
import socket
import subprocess
import tempfile
import threading
import time
import urllib.parse
import urllib.request
from pathlib import Path

from carmkin.paths import PATHS

CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
]


#: The MLflow UI's local-storage settings (key ``<name>_v<version>``, JSON values): the Assistant's
#: panel closed, its first-visit opening already done.
UI_SETTINGS = {
    "mlflow.assistant.panelOpen_v1": "false",
    "mlflow.assistant.fab.autoOpenedOnFirstLoad_v1": "true",
}


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def wait_for_server(base: str, server: subprocess.Popen, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while True:
        try:
            urllib.request.urlopen(base + "/health", timeout=5)
            return
        except OSError:
            if server.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"mlflow server at {base} did not start") from None
            time.sleep(0.5)


def run_chromium(chromium: str, profile: str, *args: str, timeout: float) -> None:
    """Headless Chromium (:data:`CHROMIUM_FLAGS`) on the browser profile ``profile`` with ``args``."""
    subprocess.run(
        [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args],
        check=True,
        capture_output=True,
        timeout=timeout,
    )


def store_ui_settings(chromium: str, profile: str, port: int) -> None:
    """Write :data:`UI_SETTINGS` into the local storage of ``127.0.0.1:port`` in a Chromium profile."""
    script = "".join(
        f"localStorage.setItem({json.dumps(k)}, {json.dumps(v)});" for k, v in UI_SETTINGS.items()
    )
    page = f"<html><body><script>{script}</script></body></html>".encode()

    class Page(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802 (http.server's name)
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.end_headers()
            self.wfile.write(page)

        def log_message(self, *args) -> None:
            pass

    server = http.server.HTTPServer(("127.0.0.1", port), Page)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        run_chromium(chromium, profile, "--dump-dom", f"http://127.0.0.1:{port}/", timeout=120)
    finally:
        server.shutdown()
        server.server_close()


def compare_url(base: str, dof: int, direction: str) -> str:
    """The UI address comparing the ``evaluate`` runs of one DoF and direction."""
    experiment = json.loads(
        urllib.request.urlopen(
            base + "/api/2.0/mlflow/experiments/get-by-name?experiment_name=carmkin", timeout=30
        ).read()
    )["experiment"]
    body = json.dumps(
        {
            "experiment_ids": [experiment["experiment_id"]],
            "max_results": 50,
            "filter": f"tags.stage = 'evaluate' and tags.dof = '{dof}' and tags.direction = '{direction}'",
        }
    ).encode()
    request = urllib.request.Request(
        base + "/api/2.0/mlflow/runs/search", data=body, headers={"Content-Type": "application/json"}
    )
    runs = [
        r["info"]["run_id"] for r in json.loads(urllib.request.urlopen(request, timeout=30).read())["runs"]
    ]
    if not runs:
        raise RuntimeError(f"no evaluate runs for {dof}-DoF {direction} in the store")
    query = urllib.parse.urlencode(
        {"runs": json.dumps(runs), "experiments": json.dumps([experiment["experiment_id"]])}
    )
    return f"{base}/#/compare-runs?{query}"


def main(argv: list[str] | None = None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", default="sqlite:///mlflow.db", help="MLflow backend store URI")
    parser.add_argument("--out", type=Path, default=PATHS.mlflow_screenshot)
    parser.add_argument("--dof", type=int, default=9)
    parser.add_argument("--direction", default="ik")
    args = parser.parse_args(argv)
    chromium = shutil.which("chromium") or "/usr/bin/chromium"
    port = free_port()
    with tempfile.TemporaryDirectory() as profile:
        store_ui_settings(chromium, profile, port)
        take_screenshot(chromium, profile, port, args.store, args.out, args.dof, args.direction)
    print(f"wrote {args.out}")
    return args.out


def take_screenshot(
    chromium: str, profile: str, port: int, store: str, out: Path, dof: int, direction: str
) -> None:
    """Start ``mlflow server`` on ``store`` at ``port`` and save its comparison view of ``dof``-DoF
    ``direction`` to ``out`` with the browser profile."""
    base = f"http://127.0.0.1:{port}"
    server = subprocess.Popen(
        [
            "mlflow",
            "server",
            "--backend-store-uri",
            store,
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--workers",
            "1",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        wait_for_server(base, server)
        url = compare_url(base, dof, direction)
        out.parent.mkdir(parents=True, exist_ok=True)
        run_chromium(
            chromium,
            profile,
            "--window-size=1600,1400",
            "--virtual-time-budget=20000",
            f"--screenshot={out.resolve()}",
            url,
            timeout=180,
        )
    finally:
        server.terminate()
        server.wait(timeout=30)


if __name__ == "__main__":
    main()
