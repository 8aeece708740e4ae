#include "cdkf/dataset/learned_kf_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>

#include "cdkf/dataset/kitti_io.h"
#include "cdkf/dataset/rng.h"
#include "cdkf/dataset/sha256.h"
#include "cdkf/geometry/iou.h"

namespace cdkf::dataset {

extern const std::string& EmbeddedLearnedKf();       // presets_generated.cpp
extern const std::string& EmbeddedLearnedKfNoise();  // presets_generated.cpp

namespace {

constexpr char kMagic[8] = {'C', 'D', 'K', 'F', 'L', 'K', 'F', '1'};

// The tensors of the file in their order (learned_kf_io.h); exactly one of m and v is set.
struct TensorRef {
  const char* name;
  Eigen::MatrixXf* m;
  Eigen::VectorXf* v;
  long rows() const { return m ? m->rows() : v->size(); }
  long cols() const { return m ? m->cols() : 1; }
  float& at(long r, long c) const { return m ? (*m)(r, c) : (*v)(r); }
};

std::array<TensorRef, 12> Tensors(filter::LearnedKfWeights& w) {
  return {{{"w1", &w.w1, nullptr},
           {"b1", nullptr, &w.b1},
           {"w2", &w.w2, nullptr},
           {"b2", nullptr, &w.b2},
           {"w3", &w.w3, nullptr},
           {"b3", nullptr, &w.b3},
           {"w_ih", &w.w_ih, nullptr},
           {"w_hh", &w.w_hh, nullptr},
           {"b_ih", nullptr, &w.b_ih},
           {"b_hh", nullptr, &w.b_hh},
           {"w_out", &w.w_out, nullptr},
           {"b_out", nullptr, &w.b_out}}};
}

void PutU32(std::string* out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

}  // namespace

filter::State BoxToState(const Box3D& b) {
  filter::State s;
  s << b.x, b.y, b.z, b.yaw, b.l, b.w, b.h;
  return s;
}

Status WriteLearnedKf(const std::string& path, const filter::LearnedKfWeights& w) {
  if (!w.ShapesValid()) return Status::InvalidArgument(path + ": weights have unexpected shapes");
  std::string out(kMagic, 8);
  filter::LearnedKfWeights copy = w;  // Tensors() hands out mutable references
  const std::array<TensorRef, 12> tensors = Tensors(copy);
  PutU32(&out, static_cast<uint32_t>(tensors.size()));
  for (const TensorRef& t : tensors) {
    PutU32(&out, static_cast<uint32_t>(t.rows()));
    PutU32(&out, static_cast<uint32_t>(t.cols()));
    for (long r = 0; r < t.rows(); ++r)
      for (long c = 0; c < t.cols(); ++c) {
        const float v = t.at(r, c);
        char b[4];
        std::memcpy(b, &v, 4);
        out.append(b, 4);
      }
  }
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return Status::IoError(path + ": cannot open for writing");
  f.write(out.data(), static_cast<std::streamsize>(out.size()));
  if (!f) return Status::IoError(path + ": write failed");
  return Status::Ok();
}

Result<filter::LearnedKfWeights> ParseLearnedKf(const std::string& bytes,
                                                const std::string& source) {
  size_t pos = 0;
  auto need = [&](size_t n) { return pos + n <= bytes.size(); };
  auto u32 = [&](uint32_t* v) {
    if (!need(4)) return false;
    *v = 0;
    for (int i = 0; i < 4; ++i)
      *v |= static_cast<uint32_t>(static_cast<unsigned char>(bytes[pos + i])) << (8 * i);
    pos += 4;
    return true;
  };
  if (!need(8) || std::memcmp(bytes.data(), kMagic, 8) != 0) {
    return Status::Corruption(source + ": not a CDKF learned-filter file (bad magic)");
  }
  pos = 8;
  uint32_t count = 0;
  if (!u32(&count) || count != 12) {
    return Status::Corruption(source + ": expected 12 tensors, got " + std::to_string(count));
  }
  filter::LearnedKfWeights w = filter::LearnedKfWeights::Zero();
  for (const TensorRef& t : Tensors(w)) {
    uint32_t rows = 0, cols = 0;
    if (!u32(&rows) || !u32(&cols))
      return Status::Corruption(source + ": truncated at tensor " + t.name);
    // w_ih is the one tensor with two valid widths: the gain with or without the noise input.
    if (t.m == &w.w_ih && rows == t.rows() && cols == filter::kGainIn + filter::kGainNoiseIn)
      w.w_ih.resize(rows, cols);
    if (rows != t.rows() || cols != t.cols()) {
      return Status::Corruption(source + ": tensor " + t.name + " is " + std::to_string(rows) +
                                "x" + std::to_string(cols) + ", expected " +
                                std::to_string(t.rows()) + "x" + std::to_string(t.cols()));
    }
    if (!need(4ull * rows * cols))
      return Status::Corruption(source + ": truncated in tensor " + t.name);
    for (uint32_t r = 0; r < rows; ++r)
      for (uint32_t c = 0; c < cols; ++c) {
        float v;
        std::memcpy(&v, bytes.data() + pos, 4);
        pos += 4;
        if (!std::isfinite(v))
          return Status::Corruption(source + ": non-finite value in " + t.name);
        t.at(r, c) = v;
      }
  }
  if (pos != bytes.size()) return Status::Corruption(source + ": trailing bytes after the tensors");
  return w;
}

Result<filter::LearnedKfWeights> ReadLearnedKf(const std::string& path) {
  // Checked before anything is read: a regular file (not a FIFO, which would block, nor a device
  // like /dev/zero, which never ends), of a weights file's size, with its magic.
  constexpr off_t kMaxBytes = 16 << 20;  // a weights file is about 30 KB
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return Status::NotFound(path + ": cannot open weights file: " + std::strerror(errno));
  std::string bytes;
  Status st = [&]() -> Status {
    struct stat info {};
    if (::fstat(fd, &info) != 0) return Status::IoError(path + ": " + std::strerror(errno));
    if (!S_ISREG(info.st_mode)) {
      return Status::InvalidArgument(path + ": not a regular file (a weights file is one)");
    }
    if (info.st_size > kMaxBytes) {
      return Status::InvalidArgument(path + ": " + std::to_string(info.st_size) +
                                     " bytes, larger than any weights file (at most " +
                                     std::to_string(kMaxBytes) + ")");
    }
    bytes.resize(static_cast<size_t>(info.st_size));
    size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::read(fd, bytes.data() + done, bytes.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      done += static_cast<size_t>(n);
      if (done >= sizeof kMagic && std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) {
        return Status::Corruption(path + ": not a CDKF learned-filter file (bad magic)");
      }
    }
    bytes.resize(done);
    return Status::Ok();
  }();
  ::close(fd);
  CDKF_RETURN_IF_ERROR(st);
  return ParseLearnedKf(bytes, path);
}

Result<filter::LearnedKfWeights> BuiltinLearnedKf() {
  return ParseLearnedKf(EmbeddedLearnedKf(), "builtin model (models/learned_kf.bin)");
}

Result<std::string> LearnedKfSha256(const std::string& weights) {
  if (weights == "builtin") return Sha256Hex(EmbeddedLearnedKf());
  if (weights == "builtin-noise") return Sha256Hex(EmbeddedLearnedKfNoise());
  return FileSha256(weights);
}

Result<filter::LearnedKfWeights> BuiltinLearnedKfNoise() {
  return ParseLearnedKf(EmbeddedLearnedKfNoise(), "builtin model (models/learned_kf_noise.bin)");
}

Result<std::vector<TrajectorySample>> BuildTrajectorySamples(
    const std::string& dir, const std::vector<std::string>& sequences, uint64_t seed,
    double miss_rate, TrainingDataStats* stats, const DetectionErrorModel* model) {
  namespace fs = std::filesystem;
  std::vector<std::string> agents;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(dir) / "detection", ec))
    if (e.is_directory()) agents.push_back(e.path().filename().string());
  std::sort(agents.begin(), agents.end());
  struct Pending {
    TrajectorySample sample;
    std::vector<int> need_residual;  // frames with no matched detection
  };
  std::vector<Pending> pending;
  // Empirical residuals (detection - truth), with the detection's sigma when there is a model.
  std::vector<filter::State> pool, pool_sigma;
  TrainingDataStats local;
  for (const std::string& name : sequences) {
    CDKF_ASSIGN_OR_RETURN(
        auto labels, ReadTrackingFile(dir + "/label/" + name + ".txt", TrackingFileKind::kLabels));
    struct Seen {
      Box3D box;
      filter::State sigma;
    };
    std::map<int, std::vector<Seen>> dets;  // frame -> boxes of all agents
    for (const std::string& a : agents) {
      CDKF_ASSIGN_OR_RETURN(auto rows,
                            ReadDetections(dir + "/detection/" + a + "/" + name + ".txt"));
      const int agent = a == "ego" ? 0 : 1;  // the error model's classes
      for (const auto& r : rows) {
        const Box3D& b = r.detection.box;
        dets[r.frame].push_back(
            {b, model ? model->Sigma(agent, std::hypot(b.x, b.z), r.detection.score, b)
                      : filter::State::Zero()});
      }
    }
    std::map<int, std::vector<std::pair<int, Box3D>>> by_id;  // id -> (frame, box)
    for (const auto& o : labels)
      if (o.type != "dontcare") by_id[o.track_id].push_back({o.frame, o.box});
    for (auto& [id, rows] : by_id) {
      std::sort(rows.begin(), rows.end(),
                [](const auto& a, const auto& b) { return a.first < b.first; });
      Pending cur;
      int last_frame = -2;
      auto flush = [&]() {
        if (cur.sample.truth.size() >= 2) pending.push_back(std::move(cur));
        cur = Pending();
      };
      for (const auto& [frame, box] : rows) {
        if (frame != last_frame + 1) flush();
        last_frame = frame;
        cur.sample.sequence = name;
        cur.sample.track_id = id;
        const filter::State truth = BoxToState(box);
        double best = 0.1;
        const Seen* match = nullptr;
        for (const Seen& d : dets[frame]) {
          const double iou = Iou3d(d.box, box);
          if (iou >= best) {
            best = iou;
            match = &d;
          }
        }
        cur.sample.truth.push_back(truth);
        if (match) {
          const filter::State r = filter::WrapDiff(BoxToState(match->box) - truth);
          pool.push_back(r);
          pool_sigma.push_back(match->sigma);
          cur.sample.measurement.push_back(truth + r);
          if (model) cur.sample.sigma.push_back(match->sigma);
          ++local.matched;
        } else {
          cur.need_residual.push_back(static_cast<int>(cur.sample.truth.size()) - 1);
          cur.sample.measurement.push_back(truth);
          if (model) cur.sample.sigma.push_back(filter::State::Zero());  // set with the draw
        }
        cur.sample.measured.push_back(1);
        ++local.boxes;
      }
      flush();
    }
  }
  if (pool.empty()) return Status::InvalidArgument(dir + ": no detection matched any ground truth");
  Rng rng(seed);
  std::vector<TrajectorySample> out;
  for (Pending& p : pending) {
    for (int f : p.need_residual) {
      const uint64_t k = rng.UniformInt(pool.size());
      p.sample.measurement[f] += pool[k];
      if (model) p.sample.sigma[f] = pool_sigma[k];
    }
    for (size_t f = 1; f < p.sample.measured.size(); ++f)
      if (rng.Bernoulli(miss_rate)) p.sample.measured[f] = 0;
    out.push_back(std::move(p.sample));
  }
  if (stats) *stats = local;
  return out;
}

}  // namespace cdkf::dataset
