#include "r2r/experiment/device_record.hpp"

namespace r2r {

const char* record_field_name(int field) {
  switch (field) {
    case kFieldVc: return "v_c";
    case kFieldTcError: return "t_c_error";
    case kFieldTnearError: return "t_near_error";
    case kFieldNrmseZ: return "nrmse_z";
    case kFieldJ: return "J";
    default: return "?";
  }
}

void DeviceRecord::resize(const RecordLayout& layout) {
  values.assign(static_cast<std::size_t>(layout.operations) * static_cast<std::size_t>(layout.fields()),
                std::numeric_limits<float>::quiet_NaN());
  flags.assign(static_cast<std::size_t>(layout.operations), 0);
  z_last.assign(static_cast<std::size_t>(layout.samples), std::numeric_limits<float>::quiet_NaN());
}

bool DeviceRecord::fits(const RecordLayout& layout) const {
  return values.size() == static_cast<std::size_t>(layout.operations) * static_cast<std::size_t>(layout.fields()) &&
         flags.size() == static_cast<std::size_t>(layout.operations) &&
         z_last.size() == static_cast<std::size_t>(layout.samples);
}

}  // namespace r2r
