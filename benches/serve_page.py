"""The page of `hexsweep serve` in headless Chromium, timed by the page's
own clock (a benchmark, not a test; README, "hexsweep serve"):

  hexsweep sweep configs/landscape-kf.toml --out out/kf     # 16384 rows
  hexsweep serve out/kf --port 8767 &
  chromedriver --port=9515 &
  python3 benches/serve_page.py http://127.0.0.1:8767/ [http://127.0.0.1:9515]

Three fresh sessions, each: when /api/rows answered, when the map was
painted (the page's `data-painted`) and when every view was ready (the
parallel coordinates drawn, the brushes warmed; after navigation); five real pointer drags on a strip, from the
last pointer event to the selected-rows count; eight pointer moves over
the map, from the move to the tooltip's text.
"""
import json, shutil, sys, urllib.request, time
W = sys.argv[2] if len(sys.argv) > 2 else 'http://127.0.0.1:9515'
PAGE = sys.argv[1]
CHROME = shutil.which('chromium') or shutil.which('chromium-browser') or shutil.which('google-chrome')
def req(method, path, body=None):
    r = urllib.request.Request(W+path, method=method, data=None if body is None else json.dumps(body).encode(), headers={'Content-Type':'application/json'})
    return json.loads(urllib.request.urlopen(r, timeout=60).read())['value']
caps={'capabilities':{'alwaysMatch':{'browserName':'chrome','goog:chromeOptions':{'args':['--headless','--no-sandbox','--disable-gpu','--window-size=1500,1100'],'binary': CHROME}}}}
def move(s, acts): req('POST', f'/session/{s}/actions', {'actions': [{'type': 'pointer', 'id': 'm', 'parameters': {'pointerType': 'mouse'}, 'actions': acts}]})
for run in range(3):
    s = req('POST','/session',caps)['sessionId']
    ex = lambda js: req('POST',f'/session/{s}/execute/sync',{'script':js,'args':[]})
    req('POST',f'/session/{s}/url',{'url': PAGE})
    t_end = time.time() + 30
    while not ex('return document.body.dataset.ready || null') and time.time() < t_end: time.sleep(0.01)
    t = ex("const r = performance.getEntriesByName(location.origin + '/api/rows')[0]; return {rows_end: r.responseEnd, painted: Number(document.body.dataset.painted), ready: performance.now()}")
    # the page's own clocks: the last pointer event before a change, the change
    ex("""window.__log = []; let last = 0;
      for (const e of ['pointermove', 'pointerup']) document.addEventListener(e, () => { last = performance.now(); }, {capture: true});
      new MutationObserver(() => window.__log.push(['count', performance.now() - last])).observe(document.getElementById('count'), {childList: true, characterData: true, subtree: true});
      return null""")
    r = ex("window.scrollTo(0,0); return window.hexsweep.stripRect(2)")
    for k in range(5):
        x0 = r['x'] + r['w'] * (0.1 + 0.05 * k); y = r['y'] + r['h'] / 2
        move(s, [{'type': 'pointerMove', 'duration': 0, 'x': int(x0), 'y': int(y)}, {'type': 'pointerDown', 'button': 0},
                 {'type': 'pointerMove', 'duration': 200, 'x': int(x0 + r['w'] * 0.3), 'y': int(y)}, {'type': 'pointerUp', 'button': 0}])
        time.sleep(0.3)
    brush = [round(v, 1) for n, v in ex("return window.__log")]
    o = ex("const c = document.querySelector('#map canvas').getBoundingClientRect(); const [ox, oy] = window.hexsweep.state.view.origin(); return {x: c.left + ox, y: c.top + oy}")
    move(s, [{'type': 'pointerMove', 'duration': 0, 'x': int(o['x'] + 100), 'y': int(o['y'] + 100)}]); time.sleep(0.3)
    ex("""window.__hov = []; let last = 0; document.addEventListener('pointermove', () => { last = performance.now(); }, {capture: true});
      const el = document.getElementById('vg-tooltip-element');
      new MutationObserver(() => window.__hov.push(performance.now() - last)).observe(el, {childList: true, subtree: true, characterData: true});
      return null""")
    for k in range(8):
        move(s, [{'type': 'pointerMove', 'duration': 0, 'x': int(o['x'] + 150 + 31 * k), 'y': int(o['y'] + 120 + 19 * k)}])
        time.sleep(0.15)
    hov = [round(v, 1) for v in ex("return window.__hov")]
    print(f"run {run}: /api/rows answered at {t['rows_end']:.0f} ms, map painted at {t['painted']:.0f} ms ({t['painted'] - t['rows_end']:.0f} ms after the answer), all views ready by {t['ready']:.0f} ms; brush event -> count updated: {brush} ms; pointer move -> tooltip text: {hov} ms")
    req('DELETE',f'/session/{s}')
