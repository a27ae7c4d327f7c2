// Why a strategy plugin could not be loaded, found or created: one kind per failure, a message naming the file.
#pragma once

#include <cstdint>
#include <string>

namespace r2r {

enum class PluginErrorKind {
  file_not_found,       // no such file
  dlopen_failed,        // the dynamic loader refused the file (message carries dlerror())
  missing_entry_point,  // no r2r_strategy_plugin_init symbol
  init_returned_null,   // the entry point returned no table
  abi_mismatch,         // table.abi_major ≠ the host's R2R_STRATEGY_ABI_MAJOR (expected vs found)
  table_too_small,      // table.struct_size < what this ABI needs (expected vs found)
  invalid_table,        // bad id, null version or a null function pointer
  duplicate_id,         // two files declare the same id (both named)
  unknown_id,           // no plugin with that id (the message lists the ids found and where)
  invalid_problem,      // the host's problem is inconsistent (checked before the plugin sees it)
  create_failed,        // the plugin's create refused (its message, e.g. an unknown option)
  model_unsupported,    // the problem needs more than the plugin's ABI minor offers (θ10 from a 1.0 plugin)
};

// Stable names for logs and the control protocol: "file_not_found", "abi_mismatch", ...
const char* to_string(PluginErrorKind kind);

struct PluginError {
  PluginErrorKind kind = PluginErrorKind::file_not_found;
  std::string file;             // the plugin file concerned ("" for unknown_id / invalid_problem)
  std::string message;          // complete sentence(s), naming the file
  std::int32_t plugin_code = 0; // create_failed: the plugin's R2R_ERR_* code
};

}  // namespace r2r
