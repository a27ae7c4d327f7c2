// Fuzz target `history`: the reader of the daemon's history segments and its quarantine (scan_history_segment,
// decode_history_line, daemon/src/history_store.hpp).
// Properties: any bytes scan without a crash; the records kept are in increasing order from the segment's
// first id, each decodes from its own line again; and what quarantine writes back (the kept records, one
// segment per run of consecutive ids) scans to exactly those records with nothing damaged and no gap, so a
// second start changes nothing. The first byte picks the segment's first id and the previous segment's last
// (the floor), so that duplicates across segments are covered too.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_check.hpp"
#include "history_store.hpp"

using r2r::daemon::decode_history_line;
using r2r::daemon::encode_history_line;
using r2r::daemon::scan_history_segment;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::int64_t first = 1 + (data[0] & 0x0f);
  const std::int64_t floor = data[0] >> 4;
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  const auto scan = scan_history_segment(text, first, floor);

  std::int64_t last = std::max(first - 1, floor);
  std::size_t lines = 0;
  for (char c : text) lines += c == '\n' ? 1 : 0;
  R2R_FUZZ_CHECK(scan.good.size() + static_cast<std::size_t>(scan.bad) == lines, "every whole line is kept or counted");
  std::uint64_t previous_end = 0;
  for (const auto& g : scan.good) {
    R2R_FUZZ_CHECK(g.k > last, "kept records are in increasing order, above the floor and the first id");
    R2R_FUZZ_CHECK(g.record.is_object() && !g.record.contains("crc") && g.record["k"] == g.k,
                   "a kept record is the object of its id, its checksum removed");
    R2R_FUZZ_CHECK(g.end_offset > previous_end && g.end_offset <= text.size() && text[g.end_offset - 1] == '\n',
                   "a record's end is its own newline");
    previous_end = g.end_offset;
    last = g.k;
  }

  // Written back as quarantine does: contiguous pieces, each line encoded afresh.
  std::vector<std::pair<std::int64_t, std::string>> pieces;
  std::int64_t next = 0;
  for (const auto& g : scan.good) {
    if (pieces.empty() || g.k != next) pieces.emplace_back(g.k, "");
    pieces.back().second += encode_history_line(g.record);
    next = g.k + 1;
  }
  std::size_t at = 0;
  for (const auto& [piece_first, piece_text] : pieces) {
    const auto again = scan_history_segment(piece_text, piece_first);
    R2R_FUZZ_CHECK(again.bad == 0 && again.gaps == 0 && !again.torn_tail, "a rewritten piece is intact and contiguous");
    for (const auto& g : again.good) {
      R2R_FUZZ_CHECK(at < scan.good.size() && g.record == scan.good[at].record, "the rewrite keeps every record as it was");
      nlohmann::json back;
      std::string why;
      const std::string line = encode_history_line(g.record);
      R2R_FUZZ_CHECK(decode_history_line(std::string_view(line).substr(0, line.size() - 1), &back, &why) &&
                         back == g.record,
                     "encode and decode are inverse");
      ++at;
    }
  }
  R2R_FUZZ_CHECK(at == scan.good.size(), "no record is lost by the rewrite");
  return 0;
}
