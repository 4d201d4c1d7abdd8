"""The report page (``report.html`` written by ``ros2 run exo_bringup report``) in a real browser.

Debian's headless Chromium (``/usr/bin/chromium``, installed by scripts/setup.sh) opens the page by
its file:// URL and is driven through the DevTools protocol over ``--remote-debugging-pipe`` (the
transport Puppeteer and Playwright use): no network port, no driver download, no extra Python
package. The test checks that every <img> loaded (complete, naturalWidth > 0), that the page made
no console error, uncaught exception or failed/errored resource load, that it loaded nothing but
local files, and keeps a full-page PNG screenshot: ``tmp_path/report.png``, copied to
``$EXO_TEST_ARTIFACTS/report_browser.png`` when that variable is set; the path is printed.
"""

import base64
import fcntl
import importlib.util
import json
import os
import queue
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
pytest.importorskip('matplotlib')

from exo_bringup import report  # noqa: E402

CHROMIUM = '/usr/bin/chromium'
PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
TIMEOUT_S = 60.0  # for one DevTools command or event; the whole page takes a few seconds
FLAGS = (
    '--headless=new', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    '--disable-dev-shm-usage', '--no-default-browser-check', '--disable-default-apps',
    '--disable-extensions', '--disable-client-side-phishing-detection', '--hide-scrollbars',
    '--password-store=basic', '--window-size=1280,1000',
    # no host name resolves: the page is local files only, and the browser reaches nothing else
    '--host-resolver-rules=MAP * ~NOTFOUND',
)


def _bag_helpers():
    """tests/exo_bringup/test_report.py (its synthetic-bag writer), imported by path."""
    path = Path(__file__).with_name('test_report.py')
    spec = importlib.util.spec_from_file_location('_exo_report_bag_helpers', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class DevToolsError(RuntimeError):
    pass


class Chromium:
    """A headless Chromium driven with the DevTools protocol over --remote-debugging-pipe:
    JSON messages separated by NUL bytes, commands on the child's fd 3, replies and events on
    its fd 4."""

    def __init__(self, workdir: Path):
        self.log_path = workdir / 'chromium.log'
        to_child_r, to_child_w = os.pipe()
        from_child_r, from_child_w = os.pipe()
        # the child's ends, moved to fds >= 10 so that the dup2s below cannot clobber them
        child_in, child_out = (fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10)
                               for fd in (to_child_r, from_child_w))
        os.close(to_child_r)
        os.close(from_child_w)

        def pipes_on_3_and_4():
            os.dup2(child_in, 3)
            os.dup2(child_out, 4)

        argv = [CHROMIUM, *FLAGS, f'--user-data-dir={workdir / "profile"}',
                '--remote-debugging-pipe', 'about:blank']
        with open(self.log_path, 'wb') as log:
            self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log, stderr=log,
                                         preexec_fn=pipes_on_3_and_4, close_fds=False,
                                         start_new_session=True)
        os.close(child_in)
        os.close(child_out)
        self._out = to_child_w
        self._in = from_child_r
        self._messages = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self._next_id = 0
        self.events = []

    def _read(self):
        buffer = b''
        while True:
            try:
                chunk = os.read(self._in, 1 << 20)
            except OSError:
                chunk = b''
            if not chunk:
                self._messages.put(None)
                return
            buffer += chunk
            *complete, buffer = buffer.split(b'\0')
            for raw in complete:
                self._messages.put(json.loads(raw))

    def _receive(self, deadline):
        try:
            message = self._messages.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            raise DevToolsError(f'no DevTools message within {TIMEOUT_S} s') from None
        if message is None:
            raise DevToolsError(f'chromium closed the DevTools pipe (exit code '
                                f'{self.proc.poll()})')
        return message

    def send(self, method, params=None, session=None):
        """Run one DevTools command and return its result (events seen meanwhile are kept)."""
        self._next_id += 1
        message = {'id': self._next_id, 'method': method, 'params': params or {}}
        if session is not None:
            message['sessionId'] = session
        data = json.dumps(message).encode() + b'\0'
        while data:
            data = data[os.write(self._out, data):]
        deadline = time.monotonic() + TIMEOUT_S
        while True:
            reply = self._receive(deadline)
            if reply.get('id') != self._next_id:
                self.events.append(reply)
                continue
            if 'error' in reply:
                raise DevToolsError(f'{method}: {reply["error"]}')
            return reply.get('result', {})

    def wait_event(self, method, session):
        """The first event ``method`` of ``session`` (already seen or still to come)."""
        deadline = time.monotonic() + TIMEOUT_S
        seen = 0
        while True:
            for event in self.events[seen:]:
                if event.get('method') == method and event.get('sessionId') == session:
                    return event
            seen = len(self.events)
            self.events.append(self._receive(deadline))

    def close(self):
        try:
            if self.proc.poll() is None:
                self.send('Browser.close')
        except (DevToolsError, OSError):
            pass
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)  # our own session (start_new_session)
            self.proc.wait(timeout=15)
        for fd in (self._out, self._in):
            try:
                os.close(fd)
            except OSError:
                pass

    def log_tail(self, lines=30):
        try:
            return '\n'.join(self.log_path.read_text(errors='replace').splitlines()[-lines:])
        except OSError:
            return ''


_IMAGES_JS = """Array.from(document.images).map(i => ({
    src: i.getAttribute('src'), url: i.currentSrc || i.src, complete: i.complete,
    naturalWidth: i.naturalWidth, naturalHeight: i.naturalHeight}))"""


def page_problems(events, session):
    """Console errors, uncaught exceptions and failed or errored resource loads of ``session``,
    and every URL the page requested."""
    problems, urls = [], []
    for event in events:
        if event.get('sessionId') != session:
            continue
        method, params = event.get('method'), event.get('params', {})
        if method == 'Runtime.consoleAPICalled' and params['type'] in ('error', 'assert'):
            text = ' '.join(str(a.get('value', a.get('description', ''))) for a in
                            params.get('args', []))
            problems.append(f'console.{params["type"]}: {text}')
        elif method == 'Runtime.exceptionThrown':
            details = params['exceptionDetails']
            problems.append('uncaught exception: '
                            + details.get('exception', {}).get('description', details['text']))
        elif method == 'Log.entryAdded' and params['entry']['level'] == 'error':
            entry = params['entry']
            problems.append(f'console error ({entry["source"]}): {entry["text"]} '
                            f'{entry.get("url", "")}'.rstrip())
        elif method == 'Network.loadingFailed':
            problems.append(f'resource load failed: {params["errorText"]} '
                            f'({params.get("type", "?")}, request {params["requestId"]})')
        elif method == 'Network.responseReceived' and params['response']['status'] >= 400:
            problems.append(f'HTTP {params["response"]["status"]}: {params["response"]["url"]}')
        elif method == 'Network.requestWillBeSent':
            urls.append(params['request']['url'])
    return problems, urls


def open_page(url, workdir):
    """Load ``url`` in a fresh headless Chromium; returns (images, problems, requested URLs,
    full-page PNG bytes)."""
    browser = Chromium(workdir)
    try:
        target = browser.send('Target.createTarget', {'url': 'about:blank'})['targetId']
        session = browser.send('Target.attachToTarget',
                               {'targetId': target, 'flatten': True})['sessionId']
        for domain in ('Page', 'Runtime', 'Log', 'Network'):
            browser.send(f'{domain}.enable', session=session)
        navigation = browser.send('Page.navigate', {'url': url}, session=session)
        if 'errorText' in navigation:
            raise DevToolsError(f'navigation to {url} failed: {navigation["errorText"]}')
        browser.wait_event('Page.loadEventFired', session)
        images = browser.send('Runtime.evaluate', {'expression': _IMAGES_JS,
                                                   'returnByValue': True},
                              session=session)['result']['value']
        size = browser.send('Page.getLayoutMetrics', session=session)['cssContentSize']
        shot = browser.send('Page.captureScreenshot', {
            'format': 'png', 'captureBeyondViewport': True,
            'clip': {'x': 0, 'y': 0, 'width': size['width'], 'height': size['height'],
                     'scale': 1}}, session=session)
        problems, urls = page_problems(browser.events, session)
        return images, problems, urls, base64.b64decode(shot['data'])
    except DevToolsError as exc:
        raise DevToolsError(f'{exc}\n--- chromium output ---\n{browser.log_tail()}') from None
    finally:
        browser.close()


def keep_screenshot(png: bytes, tmp_path: Path, capsys, record_property) -> Path:
    shot = tmp_path / 'report.png'
    shot.write_bytes(png)
    artifacts = os.environ.get('EXO_TEST_ARTIFACTS')
    if artifacts:
        Path(artifacts).mkdir(parents=True, exist_ok=True)
        shot = Path(shutil.copyfile(shot, Path(artifacts) / 'report_browser.png')).resolve()
    record_property('screenshot', str(shot))
    with capsys.disabled():
        print(f'\nreport page screenshot: {shot}')
    return shot


@pytest.mark.slow
def test_report_page_in_headless_chromium(tmp_path, capsys, record_property):
    if not os.access(CHROMIUM, os.X_OK):
        pytest.fail(f'{CHROMIUM} is not installed: run scripts/setup.sh (it installs Debian\'s '
                    f'chromium and chromium-driver)', pytrace=False)
    helpers = _bag_helpers()
    first = helpers.write_bag(tmp_path / 'mfc', amp=0.02)
    second = helpers.write_bag(tmp_path / 'mfanftsmc', amp=0.008, phase=0.4)
    out = tmp_path / 'report'
    assert report.main([str(first), str(second), '--out', str(out), '--quiet']) == 0
    capsys.readouterr()
    page = out / 'report.html'
    doc = json.loads((out / 'metrics.json').read_text())
    expected = sorted(name for name in doc['figures'].values() if name)
    assert len(expected) == 4, doc['figures']

    images, problems, urls, png = open_page(page.resolve().as_uri(), tmp_path)
    shot = keep_screenshot(png, tmp_path, capsys, record_property)

    broken = [f'<img src="{i["src"]}"> did not load ({i["url"]}: complete={i["complete"]}, '
              f'naturalWidth={i["naturalWidth"]})' for i in images
              if not (i['complete'] and i['naturalWidth'] > 0 and i['naturalHeight'] > 0)]
    assert not broken + problems, 'the report page in Chromium:\n' + '\n'.join(broken + problems)
    assert sorted(i['src'] for i in images) == expected, images
    remote = [u for u in urls if not u.startswith('file://')]
    assert urls and not remote, f'the page requested non-local URLs: {remote}'
    # the screenshot is a real, non-blank picture of the whole page
    assert png[:8] == PNG_SIGNATURE
    import matplotlib.image
    pixels = matplotlib.image.imread(str(shot))
    assert pixels.shape[1] >= 1000 and pixels.shape[0] > 1000, pixels.shape
    assert float(pixels.std()) > 0.01
