// Wire <-> C conversion of the DDS adapter: see dds_codec.h.
#include "dds_codec.h"

#include <limits>

namespace cdkf::transport::internal {
namespace {

cdkf_Box ToC(const Box3D& b) { return cdkf_Box{b.x, b.y, b.z, b.l, b.w, b.h, b.yaw}; }
Box3D FromC(const cdkf_Box& b) {
  Box3D r;
  r.x = b.x;
  r.y = b.y;
  r.z = b.z;
  r.l = b.l;
  r.w = b.w;
  r.h = b.h;
  r.yaw = b.yaw;
  return r;
}

template <typename Seq, typename Elem>
void SetSeq(Seq* seq, Elem* data, size_t n) {
  seq->_maximum = static_cast<uint32_t>(n);
  seq->_length = static_cast<uint32_t>(n);
  seq->_buffer = n > 0 ? data : nullptr;
  seq->_release = false;
}

}  // namespace

Codec<FrameBatch>::Encoded::Encoded(const FrameBatch& b) {
  size_t n_agents = 0, n_dets = 0, n_gt = 0;
  for (const Frame& f : b.frames) {
    n_agents += f.agents.size();
    n_gt += f.ground_truth.size();
    for (const AgentFrame& a : f.agents) n_dets += a.detections.size();
  }
  frames.resize(b.frames.size());
  agents.resize(n_agents);
  detections.resize(n_dets);
  ground_truth.resize(n_gt);
  size_t ia = 0, id = 0, ig = 0;
  for (size_t i = 0; i < b.frames.size(); ++i) {
    const Frame& f = b.frames[i];
    cdkf_Frame& cf = frames[i];
    cf.sequence = Str(f.sequence);
    cf.frame = f.frame;
    cf.timestamp = f.timestamp;
    cf.has_ground_truth = f.has_ground_truth;
    SetSeq(&cf.agents, agents.data() + ia, f.agents.size());
    for (const AgentFrame& a : f.agents) {
      cdkf_AgentFrame& ca = agents[ia++];
      ca.agent = Str(a.agent);
      for (size_t k = 0; k < 16; ++k) ca.ego_T_agent[k] = a.ego_T_agent[k];
      ca.age = a.age;
      SetSeq(&ca.detections, detections.data() + id, a.detections.size());
      for (const Detection& d : a.detections) {
        detections[id++] = cdkf_Detection{ToC(d.box), d.score, d.type};
      }
    }
    SetSeq(&cf.ground_truth, ground_truth.data() + ig, f.ground_truth.size());
    for (const GtBox& g : f.ground_truth) {
      ground_truth[ig++] = cdkf_GtBox{ToC(g.box), g.id, Str(g.type)};
    }
  }
  c.client_id = Str(b.client_id);
  c.request_id = b.request_id;
  c.run_id = b.run_id;
  c.batch = b.batch;
  SetSeq(&c.frames, frames.data(), frames.size());
}

FrameBatch Codec<FrameBatch>::Decode(const C& c) {
  FrameBatch b;
  b.client_id = Str(c.client_id);
  b.request_id = c.request_id;
  b.run_id = c.run_id;
  b.batch = c.batch;
  b.frames.resize(c.frames._length);
  for (uint32_t i = 0; i < c.frames._length; ++i) {
    const cdkf_Frame& cf = c.frames._buffer[i];
    Frame& f = b.frames[i];
    f.sequence = Str(cf.sequence);
    f.frame = cf.frame;
    f.timestamp = cf.timestamp;
    f.has_ground_truth = cf.has_ground_truth;
    f.agents.resize(cf.agents._length);
    for (uint32_t j = 0; j < cf.agents._length; ++j) {
      const cdkf_AgentFrame& ca = cf.agents._buffer[j];
      AgentFrame& a = f.agents[j];
      a.agent = Str(ca.agent);
      for (size_t k = 0; k < 16; ++k) a.ego_T_agent[k] = ca.ego_T_agent[k];
      a.age = ca.age;
      a.detections.resize(ca.detections._length);
      for (uint32_t k = 0; k < ca.detections._length; ++k) {
        const cdkf_Detection& cd = ca.detections._buffer[k];
        a.detections[k] = Detection{FromC(cd.box), cd.score, cd.type};
      }
    }
    f.ground_truth.resize(cf.ground_truth._length);
    for (uint32_t k = 0; k < cf.ground_truth._length; ++k) {
      const cdkf_GtBox& cg = cf.ground_truth._buffer[k];
      f.ground_truth[k] = GtBox{FromC(cg.box), cg.id, Str(cg.type)};
    }
  }
  return b;
}

Status CheckSizes(const Request&) { return Status::Ok(); }
Status CheckSizes(const Reply&) { return Status::Ok(); }
Status CheckSizes(const FrameBatch& b) {
  constexpr size_t kMax = std::numeric_limits<uint32_t>::max();
  if (b.frames.size() > kMax) return Status::InvalidArgument("frames: too many for the wire");
  for (size_t i = 0; i < b.frames.size(); ++i) {
    const Frame& f = b.frames[i];
    if (f.agents.size() > kMax || f.ground_truth.size() > kMax) {
      return Status::InvalidArgument("frames[" + std::to_string(i) + "]: too many elements");
    }
    for (const AgentFrame& a : f.agents) {
      if (a.detections.size() > kMax) {
        return Status::InvalidArgument("frames[" + std::to_string(i) + "]: too many detections");
      }
    }
  }
  return Status::Ok();
}

}  // namespace cdkf::transport::internal
