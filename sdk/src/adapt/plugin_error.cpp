#include "r2r/adapt/plugin_error.hpp"

namespace r2r {

const char* to_string(PluginErrorKind kind) {
  switch (kind) {
    case PluginErrorKind::file_not_found: return "file_not_found";
    case PluginErrorKind::dlopen_failed: return "dlopen_failed";
    case PluginErrorKind::missing_entry_point: return "missing_entry_point";
    case PluginErrorKind::init_returned_null: return "init_returned_null";
    case PluginErrorKind::abi_mismatch: return "abi_mismatch";
    case PluginErrorKind::table_too_small: return "table_too_small";
    case PluginErrorKind::invalid_table: return "invalid_table";
    case PluginErrorKind::duplicate_id: return "duplicate_id";
    case PluginErrorKind::unknown_id: return "unknown_id";
    case PluginErrorKind::invalid_problem: return "invalid_problem";
    case PluginErrorKind::create_failed: return "create_failed";
    case PluginErrorKind::model_unsupported: return "model_unsupported";
  }
  return "unknown";
}

}  // namespace r2r
