#include "r2r/experiment/record_store.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace r2r {

// The format is little-endian; writing it with memcpy of native values is only right on a little-endian host.
static_assert(std::endian::native == std::endian::little, "record files are little-endian: add byte swapping");

namespace {

constexpr char kMagic[8] = {'R', '2', 'R', 'M', 'C', 'R', 'E', 'C'};

class Writer {
 public:
  explicit Writer(std::string* out) : out_(out) {}
  template <class T>
  void put(T x) {
    char b[sizeof(T)];
    std::memcpy(b, &x, sizeof(T));
    out_->append(b, sizeof(T));
  }
  template <class T>
  void put_array(const T* p, std::size_t n) {
    out_->append(reinterpret_cast<const char*>(p), n * sizeof(T));
  }

 private:
  std::string* out_;
};

class Reader {
 public:
  explicit Reader(std::string_view bytes) : bytes_(bytes) {}
  template <class T>
  bool get(T* x) {
    if (bytes_.size() - at_ < sizeof(T)) return false;
    std::memcpy(x, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return true;
  }
  template <class T>
  bool get_array(T* p, std::size_t n) {
    if (n > (bytes_.size() - at_) / sizeof(T)) return false;
    std::memcpy(p, bytes_.data() + at_, n * sizeof(T));
    at_ += n * sizeof(T);
    return true;
  }
  bool get_text(std::size_t n, std::string* s) {
    if (bytes_.size() - at_ < n) return false;
    s->assign(bytes_.data() + at_, n);
    at_ += n;
    return true;
  }
  std::size_t remaining() const { return bytes_.size() - at_; }

 private:
  std::string_view bytes_;
  std::size_t at_ = 0;
};

std::string errno_text(int e) { return std::strerror(e); }

}  // namespace

std::string chunk_file_name(std::uint64_t chunk, const Shard& shard) {
  char buf[96];
  if (shard.count == 1)
    std::snprintf(buf, sizeof buf, "chunk-%06llu.rec", static_cast<unsigned long long>(chunk));
  else
    std::snprintf(buf, sizeof buf, "chunk-%06llu.shard-%llu-of-%llu.rec", static_cast<unsigned long long>(chunk),
                  static_cast<unsigned long long>(shard.index), static_cast<unsigned long long>(shard.count));
  return buf;
}

std::string encode_chunk(std::uint64_t fingerprint, const std::string& label, std::uint64_t chunk, const Shard& shard,
                         const RecordLayout& layout, std::span<const DeviceRecord* const> records) {
  std::string bytes;
  const std::size_t per_device = 8 + 8 + Theta::kSize * 8 + 4 * static_cast<std::size_t>(layout.operations * layout.fields()) +
                                 static_cast<std::size_t>(layout.operations) + 4 * static_cast<std::size_t>(layout.samples);
  bytes.reserve(128 + label.size() + records.size() * per_device);
  Writer w(&bytes);
  bytes.append(kMagic, sizeof kMagic);
  w.put<std::uint32_t>(kRecordFormatVersion);
  w.put<std::uint64_t>(fingerprint);
  w.put<std::uint32_t>(static_cast<std::uint32_t>(label.size()));
  bytes.append(label);
  w.put<std::uint64_t>(chunk);
  w.put<std::uint64_t>(shard.index);
  w.put<std::uint64_t>(shard.count);
  w.put<std::uint32_t>(static_cast<std::uint32_t>(layout.operations));
  w.put<std::uint32_t>(static_cast<std::uint32_t>(layout.samples));
  w.put<std::uint32_t>(static_cast<std::uint32_t>(layout.fields()));
  w.put<std::uint32_t>(static_cast<std::uint32_t>(layout.adapted.size()));
  for (int j : layout.adapted) w.put<std::uint32_t>(static_cast<std::uint32_t>(j));
  w.put<std::uint64_t>(records.size());
  for (const DeviceRecord* r : records) {
    w.put<std::uint64_t>(r->device);
    w.put<double>(r->v_c_uncontrolled);
    w.put_array(r->theta_true.v.data(), r->theta_true.v.size());
    w.put_array(r->values.data(), r->values.size());
    w.put_array(r->flags.data(), r->flags.size());
    w.put_array(r->z_last.data(), r->z_last.size());
  }
  w.put<std::uint64_t>(fnv1a64(bytes.data(), bytes.size()));
  return bytes;
}

std::string decode_chunk(std::string_view bytes, const std::string& file_name, ChunkFile* out) {
  const std::string where = "record file " + file_name + ": ";
  if (bytes.size() < sizeof kMagic + 4 + 8 || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    return where + "not a Monte Carlo record file (no R2RMCREC header)";
  std::uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  Reader r(bytes.substr(sizeof kMagic, bytes.size() - sizeof kMagic - 8));
  std::uint32_t version = 0;
  r.get(&version);
  if (version != kRecordFormatVersion)
    return where + "format version " + std::to_string(version) + ", this build reads version " +
           std::to_string(kRecordFormatVersion);
  if (fnv1a64(bytes.data(), bytes.size() - 8) != stored)
    return where + "checksum mismatch: the file is corrupt or truncated (delete it and run again with --resume)";

  ChunkFile f;
  std::uint32_t label_len = 0, ops = 0, samples = 0, fields = 0, n_adapted = 0;
  bool ok = r.get(&f.fingerprint) && r.get(&label_len) && r.get_text(label_len, &f.label) && r.get(&f.chunk) &&
            r.get(&f.shard.index) && r.get(&f.shard.count) && r.get(&ops) && r.get(&samples) && r.get(&fields) &&
            r.get(&n_adapted) && n_adapted <= static_cast<std::uint32_t>(Theta::kSize);
  for (std::uint32_t a = 0; ok && a < n_adapted; ++a) {
    std::uint32_t j = 0;
    ok = r.get(&j);
    f.layout.adapted.push_back(static_cast<int>(j));
  }
  f.layout.operations = static_cast<int>(ops);
  f.layout.samples = static_cast<int>(samples);
  if (!ok || f.layout.fields() != static_cast<int>(fields) || f.shard.count == 0)
    return where + "inconsistent header";
  std::uint64_t count = 0;
  if (!r.get(&count)) return where + "inconsistent header";
  const std::size_t per_device = 8 + 8 + Theta::kSize * 8 + 4 * static_cast<std::size_t>(ops) * fields + ops + 4 * samples;
  if (count > r.remaining() / per_device || r.remaining() != count * per_device)
    return where + "holds " + std::to_string(r.remaining()) + " bytes of records, not " + std::to_string(count) +
           " of " + std::to_string(per_device);
  f.records.resize(count);
  for (DeviceRecord& d : f.records) {
    d.resize(f.layout);
    r.get(&d.device);
    r.get(&d.v_c_uncontrolled);
    r.get_array(d.theta_true.v.data(), d.theta_true.v.size());
    r.get_array(d.values.data(), d.values.size());
    r.get_array(d.flags.data(), d.flags.size());
    r.get_array(d.z_last.data(), d.z_last.size());
  }
  *out = std::move(f);
  return {};
}

std::string read_whole_file(const std::filesystem::path& file, std::string* out) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return "cannot read " + file.string() + ": " + errno_text(errno);
  std::string bytes;
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd);
      return "cannot read " + file.string() + ": " + errno_text(e);
    }
    if (n == 0) break;
    bytes.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  *out = std::move(bytes);
  return {};
}

std::string write_file_atomically(const std::filesystem::path& file, std::string_view bytes) {
  const std::filesystem::path dir = file.parent_path().empty() ? "." : file.parent_path();
  const std::filesystem::path tmp = dir / ("." + file.filename().string() + ".tmp");
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return "cannot write " + file.string() + ": " + errno_text(errno);
  int err = 0;
  const char* p = bytes.data();
  std::size_t left = bytes.size();
  while (left > 0 && err == 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno != EINTR) err = errno;
      continue;
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (err == 0 && ::fsync(fd) != 0) err = errno;
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err == 0 && std::rename(tmp.c_str(), file.c_str()) != 0) err = errno;
  if (err != 0) {
    ::unlink(tmp.c_str());
    return "cannot write " + file.string() + ": " + errno_text(err);
  }
  // The rename is durable once the directory is synced.
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return {};
}

}  // namespace r2r
