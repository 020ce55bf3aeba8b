// sitefleet report: draws the embedded JSON (see src/export/report/data.rs) into SVG.
// Cells are [x, y], y up; SVG rows are y down, so a cell's top edge is at H - 1 - y.
(function () {
  'use strict';
  var data = JSON.parse(document.getElementById('report-data').textContent);
  var grid = data.grid;
  var W = grid.width, H = grid.height;
  var SVG_NS = 'http://www.w3.org/2000/svg';
  var MACHINE_COLOURS = ['#0072b2', '#d55e00', '#009e73', '#cc79a7', '#e69f00', '#56b4e9', '#000000', '#f0e442'];
  // ColorBrewer sequential ramps: monotone in lightness, so readable with any colour vision.
  var RAMPS = {
    roughness: ['#ffffe5', '#fff7bc', '#fee391', '#fec44f', '#fe9929', '#ec7014', '#cc4c02', '#993404', '#662506'],
    slope: ['#fff7fb', '#ece7f2', '#d0d1e6', '#a6bddb', '#74a9cf', '#3690c0', '#0570b0', '#045a8d', '#023858'],
    safety: ['#fcfbfd', '#efedf5', '#dadaeb', '#bcbddc', '#9e9ac8', '#807dba', '#6a51a3', '#54278f', '#3f007d'],
    danger: ['#fff7ec', '#fee8c8', '#fdd49e', '#fdbb84', '#fc8d59', '#ef6548', '#d7301f', '#b30000', '#7f0000'],
    other: ['#f7fcfd', '#e0ecf4', '#bfd3e6', '#9ebcda', '#8c96c6', '#8c6bb1', '#88419d', '#810f7c', '#4d004b'],
    heat: ['#ffffcc', '#ffeda0', '#fed976', '#feb24c', '#fd8d3c', '#fc4e2a', '#e31a1c', '#bd0026', '#800026']
  };
  var CONFLICT_KEYS = ['initial_vertex', 'initial_edge', 'search_vertex', 'search_edge'];

  // ---- helpers -----------------------------------------------------------------------------
  function $(id) { return document.getElementById(id); }
  function svg(name, attrs, parent) {
    var node = document.createElementNS(SVG_NS, name);
    for (var key in attrs) { node.setAttribute(key, attrs[key]); }
    if (parent) { parent.appendChild(node); }
    return node;
  }
  function html(name, attrs, parent, text) {
    var node = document.createElement(name);
    for (var key in attrs || {}) { node.setAttribute(key, attrs[key]); }
    if (text !== undefined) { node.textContent = text; }
    if (parent) { parent.appendChild(node); }
    return node;
  }
  function onGrid(c) { return c && c[0] >= 0 && c[1] >= 0 && c[0] < W && c[1] < H; }
  function top(y) { return H - 1 - y; }
  function num(v, digits) {
    if (v === null || v === undefined || !isFinite(v)) { return '–'; }
    var fixed = Number(v).toFixed(digits === undefined ? 1 : digits);
    var parts = fixed.split('.');
    parts[0] = parts[0].replace(/\B(?=(\d{3})+(?!\d))/g, '\u202f');
    return parts.join('.');
  }
  function cellText(c) { return '(' + c[0] + ', ' + c[1] + ')'; }
  function colourOf(index) { return MACHINE_COLOURS[index % MACHINE_COLOURS.length]; }
  function rampColour(ramp, f) {
    if (!isFinite(f)) { return null; }
    f = Math.max(0, Math.min(1, f)) * (ramp.length - 1);
    var i = Math.min(Math.floor(f), ramp.length - 2), t = f - i;
    var a = parseInt(ramp[i].slice(1), 16), b = parseInt(ramp[i + 1].slice(1), 16);
    var mix = function (shift) {
      var ca = (a >> shift) & 255, cb = (b >> shift) & 255;
      return Math.round(ca + (cb - ca) * t);
    };
    return 'rgb(' + mix(16) + ',' + mix(8) + ',' + mix(0) + ')';
  }
  function rampCss(ramp) { return 'linear-gradient(90deg,' + ramp.join(',') + ')'; }
  // One SVG path of unit squares: cheap even for tens of thousands of cells.
  function cellsPath(cells) {
    var d = [];
    cells.forEach(function (c) { if (onGrid(c)) { d.push('M' + c[0] + ' ' + top(c[1]) + 'h1v1h-1z'); } });
    return d.join('');
  }
  // The boundary of a set of cells: only the unit edges with no neighbour of the set across them.
  function outlinePath(cells) {
    var inside = {};
    cells.forEach(function (c) { if (onGrid(c)) { inside[c[0] + ',' + c[1]] = true; } });
    var has = function (x, y) { return inside[x + ',' + y] === true; };
    var d = [];
    cells.forEach(function (c) {
      if (!onGrid(c)) { return; }
      var x = c[0], y = c[1], r = top(y);
      if (!has(x, y + 1)) { d.push('M' + x + ' ' + r + 'h1'); }
      if (!has(x, y - 1)) { d.push('M' + x + ' ' + (r + 1) + 'h1'); }
      if (!has(x - 1, y)) { d.push('M' + x + ' ' + r + 'v1'); }
      if (!has(x + 1, y)) { d.push('M' + (x + 1) + ' ' + r + 'v1'); }
    });
    return d.join('');
  }
  // Local ISO time arithmetic in UTC, so the clock never depends on the viewer's time zone.
  var START = parseIso(data.project_start);
  function parseIso(text) {
    var m = /^(\d{4})-(\d{2})-(\d{2})[T ](\d{2}):(\d{2})(?::(\d{2})(?:\.\d+)?)?/.exec(text || '');
    if (!m) { return null; }
    return Date.UTC(+m[1], +m[2] - 1, +m[3], +m[4], +m[5], +(m[6] || 0));
  }
  function pad(n) { return (n < 10 ? '0' : '') + n; }
  function clockAt(seconds) {
    if (START === null) { return '+' + num(seconds, 0) + ' s'; }
    var d = new Date(START + Math.round(seconds * 1000));
    return d.getUTCFullYear() + '-' + pad(d.getUTCMonth() + 1) + '-' + pad(d.getUTCDate()) + ' ' +
      pad(d.getUTCHours()) + ':' + pad(d.getUTCMinutes()) + ':' + pad(d.getUTCSeconds());
  }
  function isoText(text) { return (text || '–').replace('T', ' '); }
  // The page's link fragment, e.g. `#t=5&layer=slope&hide=paths` (see docs/report.md).
  var LINK = new URLSearchParams(location.hash.replace(/^#/, ''));
  var layerValue = function (layer, x, y) { return layer.values[y * W + x]; };
  var isBlocked = function (x, y) { return !!grid.blocked[y * W + x]; };
  var cellSize = grid.cell_size_m;
  var machines = data.machines.map(function (m, index) {
    return { view: m, index: index, colour: colourOf(index), path: m.path.filter(onGrid) };
  });
  var maxStep = machines.reduce(function (acc, m) { return Math.max(acc, m.path.length - 1); }, 0);
  // Font and marker sizes in cell units, for a map about 900 px wide.
  var unit = Math.max(W, H * 1.2) / 75;

  // ---- header ------------------------------------------------------------------------------
  (function header() {
    var sizeM = W * cellSize, sizeN = H * cellSize;
    var parts = [];
    if (START !== null) { parts.push('Project start ' + clockAt(0).slice(0, 16)); }
    parts.push(W + ' × ' + H + ' cells of ' + num(cellSize, 2).replace(/\.?0+$/, '') + ' m (' +
      num(sizeM, 0) + ' × ' + num(sizeN, 0) + ' m)');
    parts.push(machines.length + (machines.length === 1 ? ' machine' : ' machines'));
    parts.push(data.points.length + (data.points.length === 1 ? ' logistic point' : ' logistic points'));
    $('subtitle').textContent = parts.join(' · ');
    var summary = $('summary');
    data.summary.forEach(function (pair) {
      var item = html('div', {}, summary);
      html('dt', {}, item, pair[0]);
      html('dd', {}, item, pair[1]);
    });
  })();

  // ---- shared map drawing --------------------------------------------------------------------
  function hatchPattern(defs, id) {
    var pattern = svg('pattern', { id: id, patternUnits: 'userSpaceOnUse', width: 0.5, height: 0.5, patternTransform: 'rotate(45)' }, defs);
    svg('rect', { width: 0.5, height: 0.5, fill: '#8d939c' }, pattern);
    svg('rect', { width: 0.22, height: 0.5, fill: '#4a4f57' }, pattern);
  }
  function drawGridLines(parent) {
    if (Math.max(W, H) > 80) { return; }
    var d = [];
    for (var x = 0; x <= W; x++) { d.push('M' + x + ' 0V' + H); }
    for (var y = 0; y <= H; y++) { d.push('M0 ' + y + 'H' + W); }
    svg('path', { d: d.join(''), stroke: '#1d2430', 'stroke-opacity': 0.09, 'stroke-width': unit * 0.05, fill: 'none' }, parent);
  }
  function blockedCells() {
    var cells = [];
    for (var y = 0; y < H; y++) { for (var x = 0; x < W; x++) { if (isBlocked(x, y)) { cells.push([x, y]); } } }
    return cells;
  }
  // Blocked cells by reason — obstacles hatched, fences solid, the rest in their own tones — so
  // the import's two blocking rules (cover share, fence lines) can be seen and checked.
  var BLOCKED_STYLE = { obstacle: 'url(#hatch)', fence: '#1d2430', outside_site: '#c9ced6', no_terrain: '#d9cdb6', too_steep: '#e3a96f' };
  var BLOCKED_LABEL = { obstacle: 'obstacle', fence: 'fence', outside_site: 'outside the site', no_terrain: 'no terrain', too_steep: 'too steep', blocked: 'blocked' };
  function drawBlocked(parent) {
    var groups = {};
    blockedCells().forEach(function (c) {
      var why = (grid.blocked_reason && grid.blocked_reason[c[1] * W + c[0]]) || 'blocked';
      (groups[why] = groups[why] || []).push(c);
    });
    var counts = [];
    Object.keys(groups).sort().forEach(function (why) {
      svg('path', { d: cellsPath(groups[why]), fill: BLOCKED_STYLE[why] || 'url(#hatch)', 'data-reason': why, 'data-cells': groups[why].length }, parent);
      counts.push(groups[why].length + ' ' + (BLOCKED_LABEL[why] || why));
    });
    var legend = $('blocked-legend');
    if (legend) {
      legend.textContent = counts.length ? 'Blocked cells: ' + counts.join(', ') + '. ' + (grid.blocking_rules || '') : '';
    }
  }
  function drawPoints(parent, withLabels) {
    data.points.forEach(function (point) {
      var group = svg('g', { 'class': 'point', 'data-point': point.name }, parent);
      svg('path', { d: cellsPath(point.cells), fill: '#ffffff', 'fill-opacity': 0.55 }, group);
      svg('path', { d: outlinePath(point.cells), fill: 'none', stroke: '#1d2430', 'stroke-width': unit * 0.14, 'stroke-linecap': 'square' }, group);
      if (onGrid(point.access)) {
        var ax = point.access[0] + 0.5, ay = top(point.access[1]) + 0.5, r = Math.max(unit * 0.45, Math.min(0.22, unit * 1.2));
        svg('path', { d: 'M' + ax + ' ' + (ay - r) + 'L' + (ax + r) + ' ' + ay + 'L' + ax + ' ' + (ay + r) + 'L' + (ax - r) + ' ' + ay + 'Z', fill: '#1d2430', stroke: '#fff', 'stroke-width': unit * 0.08 }, group);
      }
      if (withLabels) {
        var cells = point.cells.filter(onGrid);
        if (!cells.length) { return; }
        // The label sits just above the area (below it at the north edge), clear of machines inside.
        var cx = 0, maxY = -1, minY = H;
        cells.forEach(function (c) { cx += c[0] + 0.5; maxY = Math.max(maxY, c[1]); minY = Math.min(minY, c[1]); });
        cx /= cells.length;
        var above = top(maxY) >= unit * 1.3;
        var ly = above ? top(maxY) - unit * 0.5 : top(minY) + 1 + unit * 1.2;
        var label = svg('text', { x: Math.max(unit * 5, Math.min(W - unit * 5, cx)), y: ly, 'text-anchor': 'middle', 'font-size': unit * 1.0, 'font-weight': 600, fill: '#1d2430', 'class': 'halo', 'stroke-width': unit * 0.35 }, group);
        label.textContent = point.name;
        var role = svg('tspan', { 'font-weight': 400, fill: '#5b6576' }, label);
        role.textContent = ' · ' + point.role;
      }
    });
  }
  function svgPointToCell(svgNode, event) {
    var pt = svgNode.createSVGPoint();
    pt.x = event.clientX; pt.y = event.clientY;
    var matrix = svgNode.getScreenCTM();
    if (!matrix) { return null; }
    var local = pt.matrixTransform(matrix.inverse());
    var x = Math.floor(local.x), y = H - 1 - Math.floor(local.y);
    return onGrid([x, y]) ? [x, y] : null;
  }
  function niceLength(target) {
    var power = Math.pow(10, Math.floor(Math.log(target) / Math.LN10));
    var best = power;
    [1, 2, 5, 10].forEach(function (k) { if (k * power <= target) { best = k * power; } });
    return best;
  }

  // ---- the site map --------------------------------------------------------------------------
  var map = $('map');
  var strip = unit * 4.2;
  map.setAttribute('viewBox', '0 0 ' + W + ' ' + (H + strip));
  var defs = svg('defs', {}, map);
  hatchPattern(defs, 'hatch');
  svg('rect', { x: 0, y: 0, width: W, height: H, fill: '#fbfcfd' }, map);
  var layerImage = svg('image', { x: 0, y: 0, width: W, height: H, preserveAspectRatio: 'none', opacity: 0.8, style: 'image-rendering:pixelated' }, map);
  var blockedLayer = svg('g', { 'class': 'blocked' }, map);
  drawBlocked(blockedLayer);
  drawGridLines(map);
  svg('rect', { x: 0, y: 0, width: W, height: H, fill: 'none', stroke: '#1d2430', 'stroke-width': unit * 0.12 }, map);
  var suggestionLayer = svg('g', { 'class': 'suggestion-areas', display: 'none' }, map);
  var pointLayer = svg('g', { 'class': 'points' }, map);
  drawPoints(pointLayer, true);
  var pathLayer = svg('g', { 'class': 'paths', fill: 'none', 'stroke-linejoin': 'round', 'stroke-linecap': 'round' }, map);
  var markerLayer = svg('g', { 'class': 'machines' }, map);

  var markerRadius = Math.max(unit * 0.7, Math.min(0.3, unit * 1.6));
  machines.forEach(function (m) {
    if (!m.path.length) { return; }
    m.points = m.path.map(function (c) { return (c[0] + 0.5) + ',' + (top(c[1]) + 0.5); });
    m.pathGroup = svg('g', { 'class': 'machine-path' }, pathLayer);
    m.markerGroup = svg('g', { 'class': 'machine' }, markerLayer);
    // A white casing keeps the path readable over any layer colour. The stretch already driven
    // is drawn thin and faded, the stretch ahead at full strength; seek() moves the split.
    svg('polyline', { points: m.points.join(' '), stroke: '#fff', 'stroke-width': unit * 0.6, 'stroke-opacity': 0.85 }, m.pathGroup);
    m.driven = svg('polyline', { stroke: m.colour, 'stroke-width': unit * 0.16, 'stroke-opacity': 0.55 }, m.pathGroup);
    m.ahead = svg('polyline', { stroke: m.colour, 'stroke-width': unit * 0.3, 'data-machine': m.view.id }, m.pathGroup);
    var start = m.path[0], goal = m.path[m.path.length - 1];
    svg('rect', { x: goal[0] + 0.5 - markerRadius * 0.7, y: top(goal[1]) + 0.5 - markerRadius * 0.7, width: markerRadius * 1.4, height: markerRadius * 1.4, fill: 'none', stroke: m.colour, 'stroke-width': unit * 0.2 }, m.pathGroup);
    svg('circle', { cx: start[0] + 0.5, cy: top(start[1]) + 0.5, r: markerRadius * 0.35, fill: m.colour }, m.pathGroup);
    m.marker = svg('circle', { 'class': 'machine-marker', 'data-machine': m.view.id, r: markerRadius, fill: m.colour, stroke: '#fff', 'stroke-width': unit * 0.18 }, m.markerGroup);
    var title = svg('title', {}, m.marker);
    title.textContent = m.view.id + ' (' + m.view.kind + ')';
    if (machines.length <= 40) {
      m.label = svg('text', { 'font-size': unit * 0.95, 'font-weight': 700, fill: '#1d2430', 'class': 'halo', 'stroke-width': unit * 0.32, 'pointer-events': 'none' }, m.markerGroup);
      m.label.textContent = m.view.id;
    }
  });

  // Clicking a machine (marker or table row) fades the others; clicking it again shows all.
  var focused = null;
  function focusMachine(index) {
    focused = focused === index ? null : index;
    machines.forEach(function (m, i) {
      var faded = focused !== null && i !== focused;
      [m.pathGroup, m.markerGroup].forEach(function (g) { if (g) { g.setAttribute('opacity', faded ? 0.18 : 1); } });
    });
    document.querySelectorAll('tr[data-index]').forEach(function (row) {
      row.classList.toggle('focused', focused !== null && Number(row.getAttribute('data-index')) === focused);
    });
  }
  machines.forEach(function (m, i) {
    if (m.marker) { m.marker.addEventListener('click', function () { focusMachine(i); }); }
  });

  // Scale bar and north arrow, in the strip below the grid.
  (function furniture() {
    var y0 = H + strip * 0.42;
    var lengthM = niceLength(W * cellSize / 4);
    var lengthCells = lengthM / cellSize;
    var g = svg('g', { 'class': 'scale-bar' }, map);
    var x0 = unit * 1.2, segments = 4, barH = unit * 0.45;
    for (var i = 0; i < segments; i++) {
      svg('rect', { x: x0 + i * lengthCells / segments, y: y0, width: lengthCells / segments, height: barH, fill: i % 2 ? '#fff' : '#1d2430', stroke: '#1d2430', 'stroke-width': unit * 0.06 }, g);
    }
    var labels = [[x0, '0'], [x0 + lengthCells, num(lengthM, lengthM < 1 ? 1 : 0) + ' m']];
    labels.forEach(function (l) {
      var t = svg('text', { x: l[0], y: y0 + barH + unit * 1.1, 'text-anchor': 'middle', 'font-size': unit * 0.9, fill: '#1d2430' }, g);
      t.textContent = l[1];
    });
    var cellNote = svg('text', { x: x0 + lengthCells + unit * 2.5, y: y0 + barH, 'font-size': unit * 0.85, fill: '#5b6576' }, g);
    cellNote.textContent = '1 cell = ' + num(cellSize, 2).replace(/\.?0+$/, '') + ' m';
    var nx = W - unit * 2, ny = H + strip * 0.6, len = unit * 0.95;
    var arrow = svg('g', { 'class': 'north-arrow', transform: 'translate(' + nx + ' ' + ny + ') rotate(' + (-(grid.north_deg || 0)) + ')' }, map);
    svg('path', { d: 'M0 ' + (-len) + 'L' + (len * 0.45) + ' ' + len + 'L0 ' + (len * 0.5) + 'Z', fill: '#1d2430' }, arrow);
    svg('path', { d: 'M0 ' + (-len) + 'L' + (-len * 0.45) + ' ' + len + 'L0 ' + (len * 0.5) + 'Z', fill: '#fff', stroke: '#1d2430', 'stroke-width': unit * 0.08 }, arrow);
    var n = svg('text', { x: 0, y: -len - unit * 0.35, 'text-anchor': 'middle', 'font-size': unit * 1.0, 'font-weight': 700, fill: '#1d2430' }, arrow);
    n.textContent = 'N';
  })();

  // Layer choice and legend.
  var layerNames = { roughness: 'Roughness', slope: 'Slope', safety: 'Safety', danger: 'Danger' };
  var currentLayer = null;
  function rampFor(name) { return RAMPS[name] || RAMPS.other; }
  function layerRange(layer) {
    var lo = Infinity, hi = -Infinity;
    layer.values.forEach(function (v) { if (v !== null && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); } });
    return lo <= hi ? [lo, hi] : [0, 0];
  }
  function showLayer(layer) {
    currentLayer = layer;
    layerImage.setAttribute('data-layer', layer ? layer.name : 'none');
    if (!layer) { layerImage.setAttribute('display', 'none'); renderLegend(); return; }
    var range = layerRange(layer), ramp = rampFor(layer.name);
    var canvas = document.createElement('canvas');
    canvas.width = W; canvas.height = H;
    var ctx = canvas.getContext('2d');
    for (var y = 0; y < H; y++) {
      for (var x = 0; x < W; x++) {
        var v = layerValue(layer, x, y);
        var colour = (v === null || !isFinite(v)) ? null : rampColour(ramp, range[1] > range[0] ? (v - range[0]) / (range[1] - range[0]) : 0);
        if (colour) { ctx.fillStyle = colour; ctx.fillRect(x, top(y), 1, 1); }
      }
    }
    layerImage.setAttribute('href', canvas.toDataURL('image/png'));
    layerImage.removeAttribute('display');
    renderLegend();
  }
  function renderLegend() {
    var legend = $('legend');
    legend.textContent = '';
    if (currentLayer) {
      var range = layerRange(currentLayer);
      html('div', {}, legend, (layerNames[currentLayer.name] || currentLayer.name) + (currentLayer.unit ? ' (' + currentLayer.unit + ')' : ''));
      html('div', { 'class': 'ramp', style: 'background:' + rampCss(rampFor(currentLayer.name)) }, legend);
      var labels = html('div', { 'class': 'ramp-labels' }, legend);
      html('span', {}, labels, num(range[0], 2));
      html('span', {}, labels, num(range[1], 2));
    }
    var items = [['hatch', 'Blocked (no machine may enter)'], ['point', 'Logistic point · ◆ access cell'], ['start', '● start · □ goal · line: planned path']];
    items.forEach(function (it) {
      var row = html('div', { 'class': 'item' }, legend);
      if (it[0] === 'hatch') { html('span', { 'class': 'swatch hatch' }, row); }
      if (it[0] === 'point') { html('span', { 'class': 'swatch', style: 'background:#fff;border:1.5px solid #1d2430' }, row); }
      if (it[0] === 'start') { html('span', { 'class': 'swatch', style: 'background:#0072b2;border-radius:50%' }, row); }
      html('span', {}, row, it[1]);
    });
  }
  (function layerChoices() {
    var box = $('layer-choices');
    var options = [null].concat(grid.layers);
    var initial = grid.layers.filter(function (l) { return l.name === 'roughness'; })[0] || grid.layers[0] || null;
    // `#layer=slope` opens on that layer, `#layer=none` on none.
    var asked = LINK.get('layer');
    if (asked === 'none') { initial = null; }
    grid.layers.forEach(function (l) { if (l.name === asked) { initial = l; } });
    options.forEach(function (layer) {
      var label = html('label', {}, box);
      var input = html('input', { type: 'radio', name: 'layer', value: layer ? layer.name : '' }, label);
      input.checked = layer === initial;
      input.addEventListener('change', function () { showLayer(layer); });
      label.appendChild(document.createTextNode(' ' + (layer ? (layerNames[layer.name] || layer.name) : 'None')));
    });
    showLayer(initial);
  })();
  // `#hide=blocked,paths` opens with those layers switched off (`blocked`, `points`, `paths`).
  var hidden = (LINK.get('hide') || '').split(',');
  function toggle(id, node) {
    var box = $(id);
    if (hidden.indexOf(id.replace(/^show-/, '')) >= 0) { box.checked = false; }
    var apply = function () { if (box.checked) { node.removeAttribute('display'); } else { node.setAttribute('display', 'none'); } };
    box.addEventListener('change', apply);
    apply();
  }
  toggle('show-blocked', blockedLayer);
  toggle('show-points', pointLayer);
  toggle('show-paths', pathLayer);
  toggle('show-suggestions', suggestionLayer);

  // Hover: the cell, its world coordinates and every layer's value.
  (function tooltip() {
    var tip = $('tooltip');
    map.addEventListener('mousemove', function (event) {
      var c = svgPointToCell(map, event);
      if (!c) { tip.hidden = true; return; }
      var east = grid.origin[0] + (c[0] + 0.5) * cellSize, north = grid.origin[1] + (c[1] + 0.5) * cellSize;
      var lines = ['Cell ' + cellText(c) + ' · E ' + num(east, 1) + ' m, N ' + num(north, 1) + ' m'];
      grid.layers.forEach(function (l) { lines.push((layerNames[l.name] || l.name) + ': ' + num(layerValue(l, c[0], c[1]), 2) + (l.unit ? ' ' + l.unit : '')); });
      if (isBlocked(c[0], c[1])) { lines.push('Blocked'); }
      tip.textContent = '';
      lines.forEach(function (line) { html('div', {}, tip, line); });
      var box = map.parentNode.getBoundingClientRect();
      tip.style.left = (event.clientX - box.left + 14) + 'px';
      tip.style.top = (event.clientY - box.top + 14) + 'px';
      tip.hidden = false;
    });
    map.addEventListener('mouseleave', function () { tip.hidden = true; });
  })();

  // ---- the animation ----------------------------------------------------------------------
  var step = 0, timer = null;
  var slider = $('slider'), timeline = $('timeline'), playButton = $('play');
  slider.max = maxStep;
  function cellAt(m, t) { return m.path[Math.min(t, m.path.length - 1)]; }
  function statusAt(m, t) {
    var last = m.path.length - 1;
    if (t >= last) { return last > 0 ? 'arrived' : 'parked'; }
    var a = m.path[t], b = m.path[t + 1];
    return a[0] === b[0] && a[1] === b[1] ? 'waiting' : 'moving';
  }
  var fleetRows = (function fleetTable() {
    var table = $('fleet-now');
    var head = html('tr', {}, html('thead', {}, table));
    ['', 'Machine', 'Cell', 'Clock', 'Status'].forEach(function (h) { html('th', {}, head, h); });
    var body = html('tbody', {}, table);
    return machines.map(function (m) {
      var row = html('tr', { 'data-machine': m.view.id, 'data-index': m.index }, body);
      row.addEventListener('click', function () { focusMachine(m.index); });
      html('span', { 'class': 'dot', style: 'background:' + m.colour }, html('td', {}, row));
      html('td', {}, row, m.view.id);
      return { cell: html('td', {}, row), clock: html('td', {}, row), status: html('td', {}, row) };
    });
  })();
  function seek(t) {
    t = Math.max(0, Math.min(maxStep, Math.round(Number(t) || 0)));
    step = t;
    var latest = 0;
    machines.forEach(function (m, i) {
      var row = fleetRows[i];
      var seconds = t * m.view.step_seconds;
      latest = Math.max(latest, seconds);
      row.clock.textContent = clockAt(seconds).slice(11);
      if (!m.marker) { row.cell.textContent = '–'; row.status.textContent = 'no path'; return; }
      var c = cellAt(m, t), cx = c[0] + 0.5, cy = top(c[1]) + 0.5;
      m.marker.setAttribute('cx', cx);
      m.marker.setAttribute('cy', cy);
      m.marker.setAttribute('data-cell-x', c[0]);
      m.marker.setAttribute('data-cell-y', c[1]);
      m.marker.setAttribute('data-step', t);
      var split = Math.min(t, m.points.length - 1);
      m.driven.setAttribute('points', m.points.slice(0, split + 1).join(' '));
      m.ahead.setAttribute('points', m.points.slice(split).join(' '));
      if (m.label) {
        m.label.setAttribute('x', cx + markerRadius * 1.15);
        m.label.setAttribute('y', cy - markerRadius * 0.9);
      }
      var status = statusAt(m, t);
      row.cell.textContent = cellText(c);
      row.status.textContent = status;
      row.status.className = 'status-' + status;
    });
    var clock = clockAt(latest);
    slider.value = t;
    $('step-label').textContent = 'Step ' + t + ' of ' + maxStep;
    $('clock').textContent = clock;
    timeline.setAttribute('data-step', t);
    timeline.setAttribute('data-clock', clock);
    return t;
  }
  function stepForward() { return seek(step + 1); }
  function pause() {
    if (timer !== null) { clearInterval(timer); timer = null; }
    playButton.textContent = 'Play';
    playButton.setAttribute('aria-label', 'Play');
  }
  function play() {
    if (step >= maxStep) { seek(0); }
    pause();
    timer = setInterval(function () { if (stepForward() >= maxStep) { pause(); } }, 1000 / Number($('speed').value));
    playButton.textContent = 'Pause';
    playButton.setAttribute('aria-label', 'Pause');
  }
  playButton.addEventListener('click', function () { if (timer === null) { play(); } else { pause(); } });
  $('speed').addEventListener('change', function () { if (timer !== null) { play(); } });
  $('step-back').addEventListener('click', function () { pause(); seek(step - 1); });
  $('step-forward').addEventListener('click', function () { pause(); stepForward(); });
  slider.addEventListener('input', function () { pause(); seek(slider.value); });
  document.addEventListener('keydown', function (event) {
    if (event.target && /INPUT|SELECT|TEXTAREA|BUTTON/.test(event.target.tagName) && event.target !== slider) { return; }
    if (event.key === ' ') { event.preventDefault(); playButton.click(); }
    if (event.target !== slider && (event.key === 'ArrowRight' || event.key === 'ArrowLeft')) {
      event.preventDefault();
      pause();
      seek(step + (event.key === 'ArrowRight' ? 1 : -1));
    }
  });

  // ---- conflicts -------------------------------------------------------------------------
  $('conflict-source').textContent = data.conflicts.source || '';
  function conflictTotal(counts, phase, type) {
    var keys = CONFLICT_KEYS.filter(function (key) {
      return (phase === 'all' || key.indexOf(phase) === 0) && (type === 'all' || key.slice(-type.length) === type);
    });
    return keys.reduce(function (acc, key) { return acc + (counts[key] || 0); }, 0);
  }
  var heat = $('heat');
  heat.setAttribute('viewBox', '0 0 ' + W + ' ' + H);
  (function heatBase() {
    var heatDefs = svg('defs', {}, heat);
    hatchPattern(heatDefs, 'hatch-heat');
    svg('rect', { x: 0, y: 0, width: W, height: H, fill: '#fbfcfd' }, heat);
    svg('path', { d: cellsPath(blockedCells()), fill: 'url(#hatch-heat)', opacity: 0.55 }, heat);
    drawGridLines(heat);
  })();
  var heatCells = svg('g', { 'class': 'heat-cells' }, heat);
  drawPoints(svg('g', { opacity: 0.8 }, heat), false);
  svg('rect', { x: 0, y: 0, width: W, height: H, fill: 'none', stroke: '#1d2430', 'stroke-width': unit * 0.12 }, heat);
  function checkedValue(name) {
    var input = document.querySelector('input[name="' + name + '"]:checked');
    return input ? input.value : 'all';
  }
  function renderHeat() {
    var phase = checkedValue('heat-phase'), type = checkedValue('heat-type');
    heatCells.textContent = '';
    var cells = data.conflicts.cells.filter(function (c) { return onGrid(c.cell); }).map(function (c) {
      return { cell: c.cell, n: conflictTotal(c.counts, phase, type) };
    }).filter(function (c) { return c.n > 0; });
    var max = cells.reduce(function (acc, c) { return Math.max(acc, c.n); }, 0);
    cells.forEach(function (c) {
      var rect = svg('rect', { x: c.cell[0], y: top(c.cell[1]), width: 1, height: 1, fill: rampColour(RAMPS.heat, max > 1 ? 0.15 + 0.85 * (c.n - 1) / (max - 1) : 0.6), 'data-count': c.n }, heatCells);
      var title = svg('title', {}, rect);
      title.textContent = 'Cell ' + cellText(c.cell) + ': ' + c.n + (c.n === 1 ? ' conflict' : ' conflicts');
      if (Math.max(W, H) <= 40) {
        var t = svg('text', { x: c.cell[0] + 0.5, y: top(c.cell[1]) + 0.55, 'text-anchor': 'middle', 'dominant-baseline': 'middle', 'font-size': Math.min(0.45, unit * 0.9), fill: c.n > max * 0.6 ? '#fff' : '#1d2430', 'pointer-events': 'none' }, heatCells);
        t.textContent = c.n;
      }
    });
    var legend = $('heat-legend');
    legend.textContent = '';
    html('div', { 'class': 'ramp', style: 'background:' + rampCss(RAMPS.heat.slice(1)) + ';margin-top:0.6rem' }, legend);
    var labels = html('div', { 'class': 'ramp-labels' }, legend);
    html('span', {}, labels, max ? '1 conflict' : 'no conflicts');
    html('span', {}, labels, max ? max + ' per cell' : '');
    var hot = $('hotspots');
    hot.textContent = '';
    if (!cells.length) { html('p', { 'class': 'empty' }, hot, 'No conflicts of this kind.'); return; }
    html('strong', {}, hot, 'Hotspots');
    var list = html('ol', {}, hot);
    cells.slice().sort(function (a, b) { return b.n - a.n || a.cell[1] - b.cell[1] || a.cell[0] - b.cell[0]; }).slice(0, 5).forEach(function (c) {
      html('li', {}, list, 'Cell ' + cellText(c.cell) + ': ' + c.n + (c.n === 1 ? ' conflict' : ' conflicts'));
    });
  }
  document.querySelectorAll('input[name="heat-phase"], input[name="heat-type"]').forEach(function (input) {
    input.addEventListener('change', renderHeat);
  });
  // `#heat=search&conflict=edge` opens the heat map on that phase and type (tests use it).
  function pickRadio(name, value) {
    document.querySelectorAll('input[name="' + name + '"]').forEach(function (input) {
      if (input.value === value) { input.checked = true; }
    });
  }
  (function heatFromLink() {
    if (LINK.get('heat')) { pickRadio('heat-phase', LINK.get('heat')); }
    if (LINK.get('conflict')) { pickRadio('heat-type', LINK.get('conflict')); }
  })();
  renderHeat();

  (function troublemakers() {
    var phases = [
      { key: 'initial', label: 'Initial paths', colour: '#0072b2' },
      { key: 'search', label: 'During search', colour: '#d55e00' }
    ];
    var key = $('troublemaker-key');
    phases.forEach(function (k) {
      var item = html('span', {}, key);
      html('span', { 'class': 'swatch', style: 'background:' + k.colour }, item);
      item.appendChild(document.createTextNode(k.label));
    });
    var chart = $('troublemakers');
    var rows = data.conflicts.machines.map(function (m) {
      return { id: m.machine, counts: m, total: (m.initial || 0) + (m.search || 0) };
    }).filter(function (r) { return r.total > 0; }).sort(function (a, b) { return b.total - a.total || (a.id < b.id ? -1 : 1); });
    if (!rows.length) {
      chart.setAttribute('viewBox', '0 0 600 30');
      var t = svg('text', { x: 0, y: 20, 'font-size': 14, fill: '#5b6576', 'font-style': 'italic' }, chart);
      t.textContent = 'No machine took part in a conflict.';
      return;
    }
    var shown = rows.slice(0, 15), rowH = 26, left = 120, right = 50, width = 600;
    var max = shown[0].total;
    chart.setAttribute('viewBox', '0 0 ' + width + ' ' + (shown.length * rowH + 26));
    shown.forEach(function (r, i) {
      var y = i * rowH + 4, x = left;
      var index = machines.findIndex(function (m) { return m.view.id === r.id; });
      var group = svg('g', { 'class': 'troublemaker', 'data-machine': r.id, 'data-total': r.total }, chart);
      svg('circle', { cx: 8, cy: y + rowH / 2 - 3, r: 5, fill: index >= 0 ? colourOf(index) : '#999' }, group);
      var name = svg('text', { x: 18, y: y + rowH / 2 + 1, 'font-size': 13, fill: '#1d2430' }, group);
      name.textContent = r.id.length > 14 ? r.id.slice(0, 13) + '…' : r.id;
      phases.forEach(function (k) {
        var n = r.counts[k.key] || 0;
        if (!n) { return; }
        var w = n / max * (width - left - right);
        var bar = svg('rect', { x: x, y: y, width: w, height: rowH - 8, fill: k.colour, 'data-phase': k.key, 'data-n': n }, group);
        var title = svg('title', {}, bar);
        title.textContent = r.id + ' · ' + k.label + ': ' + n;
        x += w;
      });
      var total = svg('text', { x: x + 6, y: y + rowH / 2 + 1, 'font-size': 13, 'font-weight': 600, fill: '#1d2430' }, group);
      total.textContent = r.total;
    });
    if (rows.length > shown.length) {
      var more = svg('text', { x: left, y: shown.length * rowH + 18, 'font-size': 12, fill: '#5b6576' }, chart);
      more.textContent = '… and ' + (rows.length - shown.length) + ' more machines with fewer conflicts';
    }
  })();

  // ---- suggestions -------------------------------------------------------------------------
  var suggestionCards = [];
  function highlightSuggestion(index) {
    suggestionLayer.textContent = '';
    suggestionCards.forEach(function (card, i) { card.classList.toggle('selected', i === index); });
    var list = index === null ? data.suggestions : [data.suggestions[index]];
    list.forEach(function (s) {
      svg('path', { d: cellsPath(s.cells), fill: '#cc79a7', 'fill-opacity': 0.35 }, suggestionLayer);
      svg('path', { d: outlinePath(s.cells), fill: 'none', stroke: '#a0406f', 'stroke-width': unit * 0.3, 'stroke-linecap': 'square' }, suggestionLayer);
    });
  }
  (function suggestions() {
    var box = $('suggestion-list');
    if (!data.suggestions.length) { html('p', { 'class': 'empty' }, box, 'No layout change improved the plan.'); return; }
    data.suggestions.forEach(function (s, index) {
      var card = html('article', { 'class': 'suggestion', id: 'topic-' + s.bcf_topic_guid }, box);
      suggestionCards.push(card);
      var h = html('h3', {}, card);
      html('span', { 'class': 'number' }, h, String(index + 1));
      h.appendChild(document.createTextNode(s.title));
      html('p', {}, card, s.sentence);
      if (s.effects.length) {
        var table = html('table', {}, card);
        var head = html('tr', {}, html('thead', {}, table));
        ['Measured', 'Now', 'With change', 'Effect'].forEach(function (t) { html('th', {}, head, t); });
        var body = html('tbody', {}, table);
        s.effects.forEach(function (e) {
          var row = html('tr', {}, body);
          var unitText = e.unit ? ' ' + e.unit : '';
          html('td', {}, row, e.label);
          html('td', {}, row, num(e.before) + unitText);
          html('td', {}, row, num(e.after) + unitText);
          var delta = e.after - e.before;
          var better = delta === 0 ? null : (delta < 0) === e.lower_is_better;
          var pct = e.before !== 0 ? ' (' + (delta > 0 ? '+' : '−') + num(Math.abs(delta / e.before) * 100, 0) + ' %)' : '';
          html('td', { 'class': better === null ? '' : better ? 'better' : 'worse' }, row,
            (delta > 0 ? '+' : delta < 0 ? '−' : '±') + num(Math.abs(delta)) + unitText + pct);
        });
      }
      var bcf = html('div', { 'class': 'bcf' }, card);
      var guid = html('span', {}, bcf, 'BCF topic ');
      html('code', { title: 'Topic GUID in suggestions.bcfzip' }, guid, s.bcf_topic_guid);
      var show = html('button', { type: 'button' }, bcf, 'Show on map');
      show.addEventListener('click', function () {
        $('show-suggestions').checked = true;
        suggestionLayer.removeAttribute('display');
        highlightSuggestion(index);
        $('plan').scrollIntoView({ behavior: 'smooth' });
      });
    });
    highlightSuggestion(null);
  })();

  // ---- timetable -------------------------------------------------------------------------
  (function timetable() {
    var kpiById = {};
    data.kpis.forEach(function (k) { kpiById[k.machine] = k; });
    var columns = [
      { label: 'Machine', value: function (r) { return r.m.view.id; }, cell: function (td, r) { html('span', { 'class': 'dot', style: 'background:' + r.m.colour }, td); td.appendChild(document.createTextNode(' ' + r.m.view.id)); } },
      { label: 'Kind', value: function (r) { return r.m.view.kind; } },
      { label: 'Trip', value: function (r) { return r.m.path.length ? cellText(r.m.path[0]) + ' → ' + cellText(r.m.path[r.m.path.length - 1]) : '–'; } },
      { label: 'Priority', value: function (r) { return r.m.view.priority; }, number: 0 },
      { label: 'Steps', value: function (r) { return Math.max(0, r.m.path.length - 1); }, number: 0 },
      { label: 'Distance (m)', value: function (r) { return r.k ? r.k.distance_m : NaN; }, number: 1 },
      { label: 'Travel (s)', value: function (r) { return r.k ? r.k.travel_s : NaN; }, number: 1 },
      { label: 'Waiting (s)', value: function (r) { return r.k ? r.k.waiting_s : NaN; }, number: 1 },
      { label: 'Cost', value: function (r) { return r.k ? r.k.cost : NaN; }, number: 2 },
      { label: 'Arrival', value: function (r) { return r.k ? r.k.arrival : ''; }, text: isoText }
    ];
    var rows = machines.map(function (m) { return { m: m, k: kpiById[m.view.id] }; });
    var table = $('kpi-table');
    var headRow = html('tr', {}, html('thead', {}, table));
    var body = html('tbody', {}, table);
    var foot = html('tfoot', {}, table);
    var sortColumn = -1, ascending = true;
    function render() {
      body.textContent = '';
      var sorted = rows.slice();
      if (sortColumn >= 0) {
        var col = columns[sortColumn];
        sorted.sort(function (a, b) {
          var va = col.value(a), vb = col.value(b);
          var cmp = typeof va === 'number' ? ((isFinite(va) ? va : -Infinity) - (isFinite(vb) ? vb : -Infinity)) : String(va).localeCompare(String(vb));
          return (ascending ? cmp : -cmp) || a.m.index - b.m.index;
        });
      }
      sorted.forEach(function (r) {
        var tr = html('tr', { 'data-machine': r.m.view.id, 'data-index': r.m.index }, body);
        tr.addEventListener('click', function () { focusMachine(r.m.index); });
        if (focused === r.m.index) { tr.classList.add('focused'); }
        columns.forEach(function (col) {
          var td = html('td', {}, tr);
          if (col.cell) { col.cell(td, r); return; }
          var v = col.value(r);
          td.textContent = col.number !== undefined ? num(v, col.number) : col.text ? col.text(v) : String(v);
        });
      });
    }
    columns.forEach(function (col, i) {
      var th = html('th', { scope: 'col', 'aria-sort': 'none' }, headRow, col.label);
      th.addEventListener('click', function () {
        ascending = sortColumn === i ? !ascending : true;
        sortColumn = i;
        headRow.querySelectorAll('th').forEach(function (other, j) { other.setAttribute('aria-sort', j === i ? (ascending ? 'ascending' : 'descending') : 'none'); });
        render();
      });
    });
    render();
    if (data.kpis.length) {
      var sum = function (key) { return data.kpis.reduce(function (acc, k) { return acc + (isFinite(k[key]) ? k[key] : 0); }, 0); };
      var latest = data.kpis.map(function (k) { return k.arrival; }).sort().pop();
      var tr = html('tr', {}, foot);
      [['Fleet', ''], ['', ''], ['', ''], ['', ''], ['', ''], [num(sum('distance_m'))], [num(sum('travel_s'))], [num(sum('waiting_s'))], [num(sum('cost'), 2)], ['last ' + isoText(latest)]].forEach(function (c) { html('td', {}, tr, c[0]); });
    }
  })();

  // ---- start -------------------------------------------------------------------------------
  // `#t=5` opens at step 5; `&steps=3` then advances the animation three times (tests use it).
  seek(LINK.get('t') || 0);
  for (var n = Math.max(0, Math.min(maxStep, parseInt(LINK.get('steps') || '0', 10) || 0)); n > 0; n--) { stepForward(); }
  // `#machine=TR-02` opens with that machine in focus, for links in e-mails and minutes.
  var focusIndex = machines.findIndex(function (m) { return m.view.id === LINK.get('machine'); });
  if (focusIndex >= 0) { focusMachine(focusIndex); }
  window.sitefleetReport = { seek: seek, stepForward: stepForward, play: play, pause: pause, focusMachine: focusMachine, maxStep: maxStep };
})();
