#include "io/checkpoint.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <new>

#include "io/output.hpp"
#include "parallel/collective.hpp"

namespace impsph {

namespace {

constexpr char magic[8] = {'I', 'M', 'P', 'S', 'P', 'H', 'C', 'K'};
constexpr std::size_t header_bytes = 64, crc_field = 48, trailer_bytes = 4;
constexpr std::size_t v4_header_bytes = 32, v4_checksum_bytes = 8;
constexpr std::size_t max_name = 4096, max_blobs = 65536;
constexpr std::size_t chunk = std::size_t(4) << 20;  // what verify() and the v4 checksum read at a time

std::uint32_t crc_of(std::uint32_t crc, const void* data, std::size_t n) {
  return n ? std::uint32_t(crc32_z(crc, static_cast<const Bytef*>(data), n)) : crc;
}

template <class T>
void put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

template <class T>
T get(const std::string& in, std::size_t at) {
  T v;
  std::memcpy(&v, in.data() + at, sizeof v);
  return v;
}

std::string versions_read() {
  return "this impsph reads versions " + std::to_string(oldest_checkpoint_version) + " to " +
         std::to_string(checkpoint_version);
}

}  // namespace

// ---- writing

void CheckpointWriter::add(const std::string& name, const void* data, std::size_t bytes) {
  Blob b;
  b.name = name;
  b.data.assign(static_cast<const char*>(data), bytes);
  blobs_.push_back(std::move(b));
}

void CheckpointWriter::add_particles(const std::string& name, const void* data, std::size_t count, std::size_t each) {
  if (has_particles_ && count != count_)
    throw std::logic_error("checkpoint blob '" + name + "': another particle count than the blobs before it");
  if (each == 0 || each > 0xffffffffu) throw std::logic_error("checkpoint blob '" + name + "': bad value size");
  has_particles_ = true;
  count_ = count;
  Blob b;
  b.name = name;
  b.each = std::uint32_t(each);
  b.values = data;
  blobs_.push_back(std::move(b));
}

std::string CheckpointWriter::head(std::uint64_t particles) const {
  std::string dir, own, per_particle;
  std::uint64_t particle_bytes = 0;
  for (const Blob& b : blobs_) {
    put(dir, std::uint32_t(b.name.size()));
    dir += b.name;
    put(dir, b.each);
    put(dir, std::uint64_t(b.each ? particles * b.each : b.data.size()));
    if (b.each) particle_bytes += particles * b.each;
    own += b.data;
  }
  const std::uint64_t head_bytes = dir.size() + own.size();
  std::string out(magic, sizeof magic);
  put(out, checkpoint_version);
  put(out, real_bytes_);
  put(out, dim_);
  put(out, std::uint32_t(blobs_.size()));
  put(out, std::uint64_t(head_bytes + particle_bytes));
  put(out, particles);
  put(out, head_bytes);
  const std::uint32_t crc = crc_of(crc_of(crc_of(0, out.data(), out.size()), dir.data(), dir.size()), own.data(), own.size());
  put(out, crc);
  put(out, std::uint32_t(0));
  put(out, std::uint64_t(0));
  return out + dir + own;
}

std::string CheckpointWriter::finish() const {
  if (comm_->distributed()) throw std::logic_error("CheckpointWriter::finish is for one process");
  std::string out = head(count_);
  for (const Blob& b : blobs_)
    if (b.each) out.append(static_cast<const char*>(b.values), count_ * b.each);
  put(out, crc_of(0, out.data(), out.size()));
  return out;
}

// Every rank writes its slice of every per-particle blob at its offset; rank 0 the header, the
// head and the trailer, whose CRC-32 it combines from the ranks' CRC-32s of their slices.
void CheckpointWriter::write(const std::filesystem::path& path) const {
  const Communicator& c = *comm_;
  const std::size_t R = std::size_t(c.size()), me = std::size_t(c.rank());
  std::vector<double> counts(R, 0.0);  // exact below 2^53 particles
  counts[me] = double(count_);
  c.sum(counts.data(), R);
  std::uint64_t first = 0, total = 0;
  for (std::size_t r = 0; r < R; ++r) {
    if (r < me) first += std::uint64_t(counts[r]);
    total += std::uint64_t(counts[r]);
  }
  const std::string prefix = c.root() ? head(total) : std::string();
  std::string head_end_bytes;  // where the per-particle data begins: rank 0's head decides
  put(head_end_bytes, std::uint64_t(prefix.size()));
  c.broadcast(head_end_bytes);
  const std::uint64_t head_end = get<std::uint64_t>(head_end_bytes, 0);

  std::string tmp;
  collectively(c, [&] {
    if (c.root()) tmp = create_temporary(path).string();
  });
  c.broadcast(tmp);
  try {
    {
      const std::unique_ptr<SharedFile> f = c.open_shared(tmp, true, path.string());
      f->write_at_all(0, prefix.data(), prefix.size());
      std::uint64_t at = head_end;
      std::string crcs;  // this rank's CRC-32 and length of its slice of each per-particle blob
      for (const Blob& b : blobs_) {
        if (!b.each) continue;
        const std::size_t bytes = count_ * b.each;
        f->write_at_all(at + first * b.each, b.values, bytes);
        put(crcs, crc_of(0, b.values, bytes));
        put(crcs, std::uint64_t(bytes));
        at += total * b.each;
      }
      const std::vector<std::string> all = c.gather(crcs);
      std::string trailer;
      if (c.root()) {
        std::uint32_t crc = crc_of(0, prefix.data(), prefix.size());
        for (std::size_t k = 0; k < crcs.size(); k += 12)
          for (const std::string& part : all)
            crc = std::uint32_t(crc32_combine(crc, get<std::uint32_t>(part, k), z_off_t(get<std::uint64_t>(part, k + 4))));
        put(trailer, crc);
      }
      f->write_at_all(at, trailer.data(), trailer.size());
      f->sync();
    }
    collectively(c, [&] {
      if (c.root()) rename_into_place(tmp, path);
    });
  } catch (...) {
    if (c.root()) ::unlink(tmp.c_str());
    throw;
  }
}

// ---- reading

void CheckpointReader::fail(const std::string& what) const {
  throw CheckpointError("checkpoint " + source_ + ": " + what);
}

void CheckpointReader::read_at(std::uint64_t at, void* data, std::size_t bytes) const {
  try {
    file_->read_at_all(at, data, bytes);
  } catch (const std::runtime_error& e) {  // raised on every rank
    fail(std::string("cannot read: ") + e.what());
  }
}

CheckpointReader::CheckpointReader(const std::string& bytes, const std::string& source)
    : CheckpointReader(std::shared_ptr<SharedFile>(memory_file(bytes)), bytes.size(), source, serial_communicator()) {
  verify();
}

CheckpointReader::CheckpointReader(std::shared_ptr<SharedFile> file, std::uint64_t size, const std::string& source,
                                   const Communicator& comm)
    : source_(source), comm_(&comm), file_(std::move(file)) {
  if (size < v4_header_bytes + v4_checksum_bytes) fail("too short to be a checkpoint (" + std::to_string(size) + " bytes)");
  std::string head(v4_header_bytes, '\0');
  read_at(0, head.data(), head.size());
  if (std::memcmp(head.data(), magic, sizeof magic) != 0) fail("not an impsph checkpoint (bad magic)");
  version_ = get<std::uint32_t>(head, 8);
  if (version_ == 4) {
    open_v4(size);
  } else if (version_ == checkpoint_version) {
    open_v5(size);
  } else {
    fail("format version " + std::to_string(version_) + " is not supported (" + versions_read() + ")");
  }
  if ((real_bytes_ != 4 && real_bytes_ != 8) || (dim_ != 2 && dim_ != 3))
    fail("unsupported precision or dimension in the header");
}

void CheckpointReader::open_v5(std::uint64_t size) {
  if (size < header_bytes + trailer_bytes)
    fail("truncated: " + std::to_string(size) + " bytes, fewer than an empty checkpoint's " +
         std::to_string(header_bytes + trailer_bytes));
  std::string h(header_bytes, '\0');
  read_at(0, h.data(), h.size());
  real_bytes_ = get<std::uint32_t>(h, 12);
  dim_ = get<std::uint32_t>(h, 16);
  const auto blobs = get<std::uint32_t>(h, 20);
  const auto payload = get<std::uint64_t>(h, 24);
  particles_ = get<std::uint64_t>(h, 32);
  const auto head_bytes = get<std::uint64_t>(h, 40);
  if (payload != size - header_bytes - trailer_bytes)
    fail("truncated or padded: the header announces " + std::to_string(payload) + " payload bytes, the file has " +
         std::to_string(size - header_bytes - trailer_bytes));
  if (head_bytes > payload || head_bytes > max_head_bytes || blobs > max_blobs)
    fail("the header announces a directory of " + std::to_string(blobs) + " blobs in " + std::to_string(head_bytes) +
         " bytes (at most " + std::to_string(max_blobs) + " in " + std::to_string(max_head_bytes) + ", within the " +
         std::to_string(payload) + " payload bytes)");
  if (particles_ > payload) fail("the header announces " + std::to_string(particles_) + " particles in " + std::to_string(payload) + " payload bytes");
  std::string head(std::size_t(head_bytes), '\0');
  read_at(header_bytes, head.data(), head.size());
  const std::uint32_t crc = crc_of(crc_of(0, h.data(), crc_field), head.data(), head.size());
  if (crc != get<std::uint32_t>(h, crc_field)) fail("checksum mismatch in the header or directory (the file is corrupt)");
  prefix_crc_ = crc_of(crc_of(0, h.data(), h.size()), head.data(), head.size());
  // The directory, then the blobs of their own; the per-particle data after the head.
  struct Own {
    std::string name;
    std::uint64_t length;
  };
  std::vector<Own> own;
  std::size_t at = 0;
  std::uint64_t own_bytes = 0, particle_at = header_bytes + head_bytes;
  for (std::uint32_t k = 0; k < blobs; ++k) {
    if (head.size() - at < 4) fail("malformed directory");
    const auto name_len = get<std::uint32_t>(head, at);
    at += 4;
    if (name_len == 0 || name_len > max_name || head.size() - at < std::size_t(name_len) + 12) fail("malformed directory");
    std::string name = head.substr(at, name_len);
    at += name_len;
    const auto each = get<std::uint32_t>(head, at);
    const auto length = get<std::uint64_t>(head, at + 4);
    at += 12;
    if (has(name) || std::any_of(own.begin(), own.end(), [&](const Own& o) { return o.name == name; }))
      fail("blob '" + name + "' appears twice");
    if (each == 0) {
      if (length > head_bytes) fail("blob '" + name + "' is larger than the head");
      own.push_back({name, length});
      own_bytes += length;
      continue;
    }
    if (length / each != particles_ || length % each != 0)
      fail("blob '" + name + "' has " + std::to_string(length) + " bytes, not " + std::to_string(particles_) +
           " particles of " + std::to_string(each));
    if (length > size - particle_at) fail("blob '" + name + "' runs past the end");
    entries_[name] = {each, particle_at, length};
    order_.push_back(name);
    particle_at += length;
  }
  if (at + own_bytes != head.size() || particle_at != header_bytes + payload)
    fail("the directory's blobs (" + std::to_string(at + own_bytes) + " + " +
         std::to_string(particle_at - header_bytes - head_bytes) + " bytes) do not add up to the header's sizes (" +
         std::to_string(head_bytes) + " + " + std::to_string(payload - head_bytes) + ")");
  for (const Own& o : own) {
    blobs_[o.name] = head.substr(at, std::size_t(o.length));
    at += std::size_t(o.length);
  }
  std::string trailer(trailer_bytes, '\0');
  read_at(size - trailer_bytes, trailer.data(), trailer.size());
  file_crc_ = get<std::uint32_t>(trailer, 0);
}

// Version 4: the blob headers are walked (their data is skipped), and the FNV-1a checksum of the
// whole file is verified once the sizes add up, streamed by rank 0.
void CheckpointReader::open_v4(std::uint64_t size) {
  std::string h(v4_header_bytes, '\0');
  read_at(0, h.data(), h.size());
  real_bytes_ = get<std::uint32_t>(h, 12);
  dim_ = get<std::uint32_t>(h, 16);
  const auto payload = get<std::uint64_t>(h, 24);
  if (payload != size - v4_header_bytes - v4_checksum_bytes)
    fail("truncated or padded: the header announces " + std::to_string(payload) + " payload bytes, the file has " +
         std::to_string(size - v4_header_bytes - v4_checksum_bytes));
  const std::uint64_t end = v4_header_bytes + payload;
  std::uint64_t at = v4_header_bytes, own_bytes = 0;
  std::map<std::string, Entry> found;
  std::vector<std::string> names;
  while (at < end) {
    if (end - at < 4 || names.size() >= max_blobs) fail("malformed blob header");
    std::uint32_t name_len = 0;
    read_at(at, &name_len, 4);
    at += 4;
    if (name_len == 0 || name_len > max_name || end - at < std::uint64_t(name_len) + 8) fail("malformed blob name");
    std::string name(name_len + 8, '\0');
    read_at(at, name.data(), name.size());
    const auto len = get<std::uint64_t>(name, name_len);
    name.resize(name_len);
    at += name_len + 8;
    if (len > end - at) fail("blob '" + name + "' runs past the end");
    if (found.count(name)) fail("blob '" + name + "' appears twice");
    const bool per_particle = name == "id" || name.rfind("field.", 0) == 0;
    found[name] = {per_particle ? (name == "id" ? 4u : real_bytes_) : 0u, at, len};
    names.push_back(name);
    if (!per_particle) own_bytes += len;
    if (own_bytes > max_head_bytes) fail("its blobs other than the particles' exceed " + std::to_string(max_head_bytes) + " bytes");
    at += len;
  }
  // The checksum, streamed by rank 0 (the other ranks make the same collective calls, of 0 bytes).
  const bool root = comm_->root();
  std::string buf;
  std::uint64_t hash = fnv1a_basis, check = 0;
  for (std::uint64_t k = 0; k < end; k += chunk) {
    buf.resize(root ? std::size_t(std::min<std::uint64_t>(chunk, end - k)) : 0);
    read_at(k, buf.data(), buf.size());
    hash = fnv1a(buf.data(), buf.size(), hash);
  }
  read_at(end, &check, root ? 8 : 0);
  Failure bad;
  if (root && check != hash) bad = {failure_kind::checkpoint, "checksum mismatch (the file is corrupt)"};
  if (const Failure all = comm_->agree(bad)) fail(all.message);
  for (const std::string& name : names) {
    const Entry& e = found[name];
    if (e.each) continue;
    std::string data(std::size_t(e.length), '\0');
    read_at(e.at, data.data(), data.size());
    blobs_[name] = std::move(data);
  }
  particles_ = 0;
  if (blobs_.count("n")) particles_ = array<std::uint64_t>("n", 1)[0];
  for (const std::string& name : names) {
    const Entry& e = found[name];
    if (!e.each) continue;
    if (e.length / e.each != particles_ || e.length % e.each != 0)
      fail("blob '" + name + "' has " + std::to_string(e.length) + " bytes, expected " +
           std::to_string(particles_ * e.each));
    entries_[name] = e;
    order_.push_back(name);
  }
}

CheckpointReader CheckpointReader::from_file(const std::string& path, const Communicator& comm) {
  std::uint64_t size = 0;
  // Only a regular file (a FIFO would block, a device never end); every rank looks.
  collectively(comm, [&] {
    const auto fail = [&](const std::string& what) -> void { throw CheckpointError("checkpoint " + path + ": " + what); };
    const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) fail(std::string("cannot open (") + std::strerror(errno) + ")");
    struct stat st {};
    const bool stat_ok = ::fstat(fd, &st) == 0;
    const int e = errno;
    ::close(fd);
    if (!stat_ok) fail(std::string("cannot stat (") + std::strerror(e) + ")");
    if (!S_ISREG(st.st_mode))
      fail(std::string("not a regular file (") +
           (S_ISDIR(st.st_mode) ? "a directory" : S_ISFIFO(st.st_mode) ? "a FIFO" : S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode) ? "a device" : "not a file") +
           "); a checkpoint is a file written by --checkpoint-every");
    size = std::uint64_t(st.st_size);
  });
  std::shared_ptr<SharedFile> file;
  collectively(comm, [&] {
    try {
      file = comm.open_shared(path, false);
    } catch (const std::runtime_error& e) {
      throw CheckpointError("checkpoint " + path + ": " + e.what());
    }
  });
  CheckpointReader r(std::move(file), size, path, comm);
  return r;
}

const std::string& CheckpointReader::blob(const std::string& name) const {
  const auto it = blobs_.find(name);
  if (it == blobs_.end()) fail(entries_.count(name) ? "blob '" + name + "' is per particle" : "blob '" + name + "' is missing");
  return it->second;
}

void CheckpointReader::read_slice(const std::string& name, std::uint64_t first, std::size_t count, std::size_t each,
                                  void* out) const {
  const auto it = entries_.find(name);
  if (it == entries_.end()) fail(blobs_.count(name) ? "blob '" + name + "' is not per particle" : "blob '" + name + "' is missing");
  const Entry& e = it->second;
  if (e.each != each) fail("blob '" + name + "' holds values of " + std::to_string(e.each) + " bytes, expected " + std::to_string(each));
  if (first > particles_ || count > particles_ - first) fail("blob '" + name + "': particles past the end asked for");
  read_at(e.at + first * each, out, count * each);
  if (version_ == checkpoint_version) read_[name] = {first, count, crc_of(0, out, count * each)};
}

// Each rank's slices of every per-particle blob (those read, else an even split read here) and
// their CRC-32s go to rank 0, which checks that they cover each blob and combines them.
void CheckpointReader::verify() const {
  if (version_ != checkpoint_version) return;  // version 4: verified when it was opened
  const std::uint64_t R = std::uint64_t(comm_->size()), me = std::uint64_t(comm_->rank());
  std::string mine;
  std::string buf;
  for (const std::string& name : order_) {
    const Entry& e = entries_.at(name);
    Slice s;
    if (const auto it = read_.find(name); it != read_.end()) {
      s = it->second;
    } else {
      s.first = particles_ * me / R;
      s.count = particles_ * (me + 1) / R - s.first;
      const std::uint64_t bytes = s.count * e.each, most = (particles_ / R + 1) * e.each;
      for (std::uint64_t k = 0; k < most; k += chunk) {  // as many calls on every rank
        const std::size_t n = std::size_t(k < bytes ? std::min<std::uint64_t>(chunk, bytes - k) : 0);
        buf.resize(n);
        read_at(e.at + s.first * e.each + k, buf.data(), n);
        s.crc = std::uint32_t(crc32_combine(s.crc, crc_of(0, buf.data(), n), z_off_t(n)));
      }
    }
    put(mine, s.first);
    put(mine, s.count);
    put(mine, s.crc);
  }
  const std::vector<std::string> all = comm_->gather(mine);
  Failure bad;
  if (comm_->root()) {
    std::uint32_t crc = prefix_crc_;
    for (std::size_t b = 0; b < order_.size() && !bad; ++b) {
      const std::uint64_t each = entries_.at(order_[b]).each;
      std::uint64_t next = 0;
      for (const std::string& part : all) {
        const std::size_t at = b * 20;
        const auto first = get<std::uint64_t>(part, at), count = get<std::uint64_t>(part, at + 8);
        if (first != next) {
          bad = {failure_kind::runtime, "checkpoint " + source_ + ": the ranks' slices of '" + order_[b] + "' do not follow each other"};
          break;
        }
        crc = std::uint32_t(crc32_combine(crc, get<std::uint32_t>(part, at + 16), z_off_t(count * each)));
        next = first + count;
      }
      if (!bad && next != particles_)
        bad = {failure_kind::runtime, "checkpoint " + source_ + ": the ranks' slices of '" + order_[b] + "' do not cover it"};
    }
    if (!bad && crc != file_crc_) bad = {failure_kind::checkpoint, "checkpoint " + source_ + ": checksum mismatch (the file is corrupt)"};
  }
  if (const Failure f = comm_->agree(bad)) raise_failure(f);
}

}  // namespace impsph
