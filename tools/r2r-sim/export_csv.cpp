#include "export_csv.hpp"

#include <charconv>
#include <cmath>

#include "export_data.hpp"

namespace r2r::sim {

namespace {

void append(std::string* text, double x) {
  if (std::isnan(x)) return;  // empty field
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, x);
  text->append(buf, ptr);
}

// Floats at their own shortest round-trip precision (the recorded values are floats).
void append(std::string* text, float x) {
  if (std::isnan(x)) return;
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, x);
  text->append(buf, ptr);
}

}  // namespace

std::string operations_csv(const RunRecords& run, std::size_t s) {
  const RecordLayout& layout = run.job.strategies[s].layout;
  const std::vector<ExportMetric> metrics = export_metrics(layout);
  std::string text = "device,k";
  for (const ExportMetric& m : metrics) text += "," + m.name;
  for (const ExportFlag& f : export_flags()) text += "," + f.name;
  text += "\n";
  for (const DeviceRecord& d : run.records[s].devices) {
    const std::string device = std::to_string(d.device);
    for (int k = 0; k < layout.operations; ++k) {
      text += device + "," + std::to_string(k + 1);
      for (const ExportMetric& m : metrics) {
        text += ",";
        append(&text, d.value(layout, k, m.field));
      }
      for (const ExportFlag& f : export_flags())
        text += (d.flags[static_cast<std::size_t>(k)] & f.bit) != 0 ? ",1" : ",0";
      text += "\n";
    }
  }
  return text;
}

std::string devices_csv(const RunRecords& run, std::size_t s) {
  std::string text = "device,v_c_uncontrolled";
  for (int j = 1; j <= 9; ++j) text += ",theta" + std::to_string(j) + "_true";
  text += "\n";
  for (const DeviceRecord& d : run.records[s].devices) {
    text += std::to_string(d.device) + ",";
    append(&text, d.v_c_uncontrolled);
    for (int j = 1; j <= 9; ++j) {
      text += ",";
      append(&text, d.theta_true(j));
    }
    text += "\n";
  }
  return text;
}

Status write_csv_export(const RunRecords& run, StagedOutput& out) {
  for (std::size_t s = 0; s < run.job.strategies.size(); ++s) {
    const std::string& label = run.job.strategies[s].strategy.label;
    if (Status st = out.write(label + ".csv", operations_csv(run, s)); !st.ok()) return st;
    if (Status st = out.write(label + "_devices.csv", devices_csv(run, s)); !st.ok()) return st;
  }
  nlohmann::json meta = export_metadata(run);
  nlohmann::json columns = nlohmann::json::object();
  for (const RunnerStrategy& st : run.job.strategies)
    for (const ExportMetric& m : export_metrics(st.layout)) columns[m.name] = m.description + " [" + m.unit + "]";
  for (const ExportFlag& f : export_flags()) columns[f.name] = f.description;
  meta["columns"] = columns;
  return out.write("metadata.json", meta.dump(2) + "\n");
}

}  // namespace r2r::sim
