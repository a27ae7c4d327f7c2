// r2rd's records against `r2r-sim run`'s operations.csv on the same config: the two front ends of one
// operation pipeline (docs/architecture.md) must write the same numbers for every field they share.
#pragma once

#include <cmath>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "daemon_test_support.hpp"

namespace r2r::daemon_test {

// operations.csv of `r2r-sim run`: one map column → value per row; an empty field is NaN.
inline std::vector<std::map<std::string, double>> read_operations_csv(const fs::path& p) {
  std::istringstream in(read_text(p));
  std::string line;
  std::getline(in, line);
  std::vector<std::string> columns;
  {
    std::istringstream h(line);
    for (std::string c; std::getline(h, c, ',');) columns.push_back(c);
  }
  std::vector<std::map<std::string, double>> rows;
  while (std::getline(in, line)) {
    std::map<std::string, double> row;
    std::size_t at = 0;
    for (const std::string& c : columns) {
      const std::size_t end = std::min(line.find(',', at), line.size());
      const std::string field = line.substr(at, end - at);
      row[c] = field.empty() ? std::nan("") : std::strtod(field.c_str(), nullptr);
      at = end + 1;
    }
    rows.push_back(row);
  }
  return rows;
}

inline double number_of(const json& v) { return v.is_number() ? v.get<double>() : std::nan(""); }

// Equal bit for bit, NaN (null in a record, an empty CSV field) equal to NaN.
inline ::testing::AssertionResult same(double record, double csv) {
  if ((std::isnan(record) && std::isnan(csv)) || record == csv) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "record " << record << " vs r2r-sim " << csv << " (Δ " << record - csv
                                       << ")";
}

// `r2r-sim run` of `config` for `operations` operations (DeviceRun: the same OperationCycle and actuate()).
// Its summary.json must say `actuation`.
inline std::vector<std::map<std::string, double>> r2r_sim_run(TempDir& d, const std::string& config, int operations,
                                                       const char* actuation, const std::string& name = "sim") {
  const fs::path out = d / name;
  const Finished sim = run({exe("r2r-sim"), "run", "--config", config, "--operations", std::to_string(operations),
                            "--out", out.string(), "--no-plot", "--quiet"},
                           d.path(), 120);
  EXPECT_EQ(sim.code, 0) << sim.err;
  if (sim.code != 0) return {};
  const json summary = json::parse(read_text(out / "summary.json"));
  EXPECT_EQ(summary["actuation"], actuation) << summary.dump();
  return read_operations_csv(out / "operations.csv");
}

// r2rd's records against r2r-sim run's rows: `keys` and x = θ̂_j/θ_nom,j of every adapted component (mapping
// stops: 1..6, 8, 9, r2r-sim's theta_over_nom_<j>), bit for bit; every operation played and told the ask.
inline void expect_records_match(const std::vector<json>& h, const std::vector<std::map<std::string, double>>& rows,
                          const std::vector<std::string>& keys) {
  ASSERT_EQ(h.size(), rows.size());
  const std::vector<int> adapted{1, 2, 3, 4, 5, 6, 8, 9};
  for (std::size_t k = 0; k < h.size(); ++k) {
    SCOPED_TRACE("operation " + std::to_string(k + 1));
    const json& rec = h[k];
    const auto& row = rows[k];
    EXPECT_EQ(rec["kind"], "planned");
    EXPECT_TRUE(rec["told"].get<bool>());
    EXPECT_EQ(rec["fallback"].get<bool>(), row.at("fallback") == 1.0);
    for (const std::string& key : keys) EXPECT_TRUE(same(number_of(rec[key]), row.at(key))) << key;
    ASSERT_EQ(rec["x"].size(), adapted.size());
    for (std::size_t a = 0; a < adapted.size(); ++a)
      EXPECT_TRUE(same(number_of(rec["x"][a]), row.at("theta_over_nom_" + std::to_string(adapted[a]))))
          << "θ" << adapted[a];
  }
  // Nelder–Mead moved (a law that played one θ̂ throughout would make the comparison weak).
  EXPECT_NE(h.back()["x"], h.front()["x"]);
}

}  // namespace r2r::daemon_test
