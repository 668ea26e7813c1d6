#include "sweep_report.hpp"
#include "output_folder.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "sweep_db.hpp"

#ifndef TRACETWIN_PLOTLY_JS
#define TRACETWIN_PLOTLY_JS ""
#endif

namespace tracetwin::tools {

namespace fs = std::filesystem;

namespace {

// JSON inside a <script>: no "</" can close it.
std::string script_safe(std::string s) {
  for (std::size_t p = 0; (p = s.find("</", p)) != std::string::npos; p += 3)
    s.replace(p, 2, "<\\/");
  return s;
}

nlohmann::json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nullptr;
}

// The page's script: it reads DATA (one object per run) and draws with Plotly.
constexpr const char* kPageScript = R"JS(
const METRICS = [
  ['executed_corrected_max_mm', 'executed corrected max (mm)'],
  ['executed_corrected_mean_mm', 'executed corrected mean (mm)'],
  ['reconstructed_max_mm', 'reconstructed max (mm)'],
  ['orientation_mean_deg', 'orientation mean (°)'],
];
const el = (tag, text) => { const e = document.createElement(tag); if (text !== undefined) e.textContent = text; return e; };
const body = document.getElementById('content');
const scenarios = [...new Set(DATA.map(r => r.scenario))];
const setKey = r => JSON.stringify(r.parameters);
const sets = [...new Set(DATA.map(setKey))];
const keys = [...new Set(DATA.flatMap(r => Object.keys(r.parameters)))];
const varied = keys.filter(k => new Set(DATA.map(r => JSON.stringify(r.parameters[k]))).size > 1);
const counts = {};
DATA.forEach(r => counts[r.status] = (counts[r.status] || 0) + 1);
body.appendChild(el('p', `${DATA.length} runs: ` + Object.entries(counts).map(([s, n]) => `${n} ${s}`).join(', ') +
  `; ${scenarios.length} scenario(s), ${sets.length} parameter set(s); parameters varied: ${varied.join(', ') || 'none'}.`));

// Each metric against each varied parameter, one trace per scenario.
for (const k of varied) {
  body.appendChild(el('h2', k));
  for (const [m, label] of METRICS) {
    if (!DATA.some(r => r[m] !== null)) continue;
    const div = el('div'); div.className = 'plot'; body.appendChild(div);
    const traces = scenarios.map(s => {
      const rs = DATA.filter(r => r.scenario === s && r[m] !== null && k in r.parameters);
      return { type: 'scatter', mode: 'markers', name: s, x: rs.map(r => r.parameters[k]), y: rs.map(r => r[m]),
               text: rs.map(r => `seed ${r.seed}, ${r.status}`) };
    });
    Plotly.newPlot(div, traces, { title: label + ' against ' + k, xaxis: { title: k }, yaxis: { title: label },
                                  margin: { t: 40 } }, { responsive: true });
  }
}

// Pass rate per parameter set and scenario.
body.appendChild(el('h2', 'pass rate per parameter set'));
const table = el('table');
const head = el('tr'); head.appendChild(el('th', 'parameters'));
scenarios.forEach(s => head.appendChild(el('th', s))); head.appendChild(el('th', 'all'));
table.appendChild(head);
for (const p of sets) {
  const tr = el('tr'); tr.appendChild(el('td', p));
  for (const s of [...scenarios, null]) {
    const rs = DATA.filter(r => setKey(r) === p && (s === null || r.scenario === s));
    const n = rs.filter(r => r.pass).length;
    const td = el('td', rs.length ? `${n}/${rs.length}` : '');
    if (rs.length) td.style.background = `hsl(${Math.round(120 * n / rs.length)}, 60%, 80%)`;
    tr.appendChild(td);
  }
  table.appendChild(tr);
}
body.appendChild(table);

// Accuracy against compute per parameter set, and the sets no other beats in both.
const p90 = v => { const s = [...v].sort((a, b) => a - b); return s[Math.min(s.length - 1, Math.ceil(0.9 * s.length) - 1)]; };
const mean = v => v.reduce((a, b) => a + b, 0) / v.length;
const accuracyMetric = DATA.some(r => r.executed_corrected_max_mm !== null) ? 'executed_corrected_max_mm' : 'reconstructed_max_mm';
const points = sets.map(p => {
  const rs = DATA.filter(r => setKey(r) === p && r[accuracyMetric] !== null && r.compute_seconds !== null);
  return rs.length ? { p, x: mean(rs.map(r => r.compute_seconds)), y: p90(rs.map(r => r[accuracyMetric])) } : null;
}).filter(x => x);
const front = points.filter(a => !points.some(b => b !== a && b.x <= a.x && b.y <= a.y && (b.x < a.x || b.y < a.y)))
                    .sort((a, b) => a.x - b.x);
body.appendChild(el('h2', 'accuracy against compute'));
const pdiv = el('div'); pdiv.className = 'plot'; body.appendChild(pdiv);
Plotly.newPlot(pdiv, [
  { type: 'scatter', mode: 'markers', name: 'parameter sets', x: points.map(q => q.x), y: points.map(q => q.y), text: points.map(q => q.p) },
  { type: 'scatter', mode: 'lines+markers', name: 'Pareto front', x: front.map(q => q.x), y: front.map(q => q.y), text: front.map(q => q.p) },
], { title: `90th percentile of ${accuracyMetric} against mean compute, per parameter set`,
     xaxis: { title: 'compute per run (s)' }, yaxis: { title: accuracyMetric }, margin: { t: 40 } }, { responsive: true });

// Best and worst runs.
const ranked = DATA.filter(r => r[accuracyMetric] !== null).sort((a, b) => a[accuracyMetric] - b[accuracyMetric]);
const listRuns = (title, rs) => {
  body.appendChild(el('h2', title));
  const t = el('table');
  const h = el('tr'); ['scenario', 'seed', 'parameters', 'status', accuracyMetric, 'report'].forEach(x => h.appendChild(el('th', x)));
  t.appendChild(h);
  for (const r of rs) {
    const tr = el('tr');
    [r.scenario, r.seed, JSON.stringify(r.parameters), r.status, r[accuracyMetric].toFixed(3)].forEach(x => tr.appendChild(el('td', String(x))));
    const td = el('td'); const a = el('a', 'report.html'); a.href = r.report; td.appendChild(a); tr.appendChild(td);
    t.appendChild(tr);
  }
  body.appendChild(t);
};
listRuns('best runs', ranked.slice(0, 5));
listRuns('worst runs', ranked.slice(-5).reverse());
const failed = DATA.filter(r => r.status === 'error' || r.status === 'crash');
if (failed.length) {
  body.appendChild(el('h2', 'runs that failed'));
  const ul = el('ul');
  failed.forEach(r => ul.appendChild(el('li', `${r.scenario} seed ${r.seed} ${JSON.stringify(r.parameters)}: ${r.error}`)));
  body.appendChild(ul);
}
)JS";

nlohmann::json load_report(const std::string& path) {
  const fs::path p = fs::is_directory(path) ? fs::path(path) / "report.json" : fs::path(path);
  std::ifstream in(p);
  if (!in) throw std::runtime_error("compare: no report " + p.string());
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error("compare: " + p.string() + " is not JSON: " + e.what());
  }
}

std::string shown(const nlohmann::json& v) {
  if (v.is_null()) return "-";
  if (v.is_number_float()) {
    std::ostringstream s;
    s << std::setprecision(6) << v.get<double>();
    return s.str();
  }
  return v.dump();
}

}  // namespace

int write_sweep_report(const std::string& db_path, std::string out_file, std::ostream& out) {
  if (!fs::is_regular_file(db_path))
    throw std::runtime_error("sweep report: no database " + db_path);
  if (out_file.empty()) out_file = fs::path(db_path).replace_extension(".html").string();
  const SweepDb db(db_path);
  const fs::path page_dir = fs::absolute(out_file).parent_path();
  nlohmann::json data = nlohmann::json::array();
  for (const auto& r : db.rows()) {
    nlohmann::json j;
    j["scenario"] = r.scenario;
    j["seed"] = r.seed;
    j["parameters"] = nlohmann::json::parse(r.parameters);
    j["status"] = r.status;
    j["pass"] = r.pass;
    j["error"] = r.error;
    j["executed_corrected_max_mm"] = number_or_null(r.executed_corrected_max_mm);
    j["executed_corrected_mean_mm"] = number_or_null(r.executed_corrected_mean_mm);
    j["reconstructed_max_mm"] = number_or_null(r.reconstructed_max_mm);
    j["orientation_mean_deg"] = number_or_null(r.orientation_mean_deg);
    j["compute_seconds"] = number_or_null(r.compute_seconds);
    j["report"] =
        r.report_dir.empty()
            ? std::string()
            : (fs::relative(fs::absolute(r.report_dir), page_dir) / "report.html").string();
    data.push_back(std::move(j));
  }
  std::error_code ec;
  fs::create_directories(page_dir, ec);
  std::ofstream f(out_file);
  if (!f) throw std::runtime_error("sweep report: cannot write " + out_file);
  f << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>sweep "
    << fs::path(db_path).stem().string() << "</title><style>body{font-family:sans-serif;margin:2em}"
    << "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px;font-size:90%}"
    << ".plot{width:100%;max-width:900px;height:380px}</style><script>"
    << file_bytes(TRACETWIN_PLOTLY_JS) << "</script></head><body><h1>sweep "
    << fs::path(db_path).stem().string()
    << "</h1><div id=\"content\"></div><script>const DATA = " << script_safe(data.dump()) << ";"
    << kPageScript << "</script></body></html>\n";
  if (!f) throw std::runtime_error("sweep report: cannot write " + out_file);
  out << "sweep report: " << data.size() << " runs from " << db_path << " into " << out_file
      << "\n";
  return 0;
}

int compare_reports(const std::string& a_path, const std::string& b_path, std::ostream& out) {
  const auto a = load_report(a_path).flatten(), b = load_report(b_path).flatten();
  std::set<std::string> keys;
  for (const auto& [k, v] : a.items()) keys.insert(k);
  for (const auto& [k, v] : b.items()) keys.insert(k);
  std::size_t same = 0, differ = 0;
  out << std::left << std::setw(58) << "field" << std::setw(14) << "A" << std::setw(14) << "B"
      << "B - A\n";
  for (const auto& k : keys) {
    // Wall-clock times and the per-target series differ run to run and say nothing here.
    if (k.find("/seconds") != std::string::npos || k.find("per_target") != std::string::npos ||
        k.find("/timing") == 0)
      continue;
    const nlohmann::json va = a.contains(k) ? a[k] : nlohmann::json(),
                         vb = b.contains(k) ? b[k] : nlohmann::json();
    if (va == vb) {
      ++same;
      continue;
    }
    ++differ;
    out << std::setw(58) << k.substr(1) << std::setw(14) << shown(va) << std::setw(14) << shown(vb);
    if (va.is_number() && vb.is_number()) {
      const double d = vb.get<double>() - va.get<double>();
      out << (d > 0 ? "+" : "") << shown(d);
    }
    out << "\n";
  }
  out << differ << " field(s) differ, " << same << " agree\n";
  return 0;
}

}  // namespace tracetwin::tools
