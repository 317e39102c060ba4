#include "envs/contact/compound_pair_algorithm.h"

#include <cstring>
#include <memory>
#include <new>

#include <BulletCollision/CollisionDispatch/btCollisionObjectWrapper.h>
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>
#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <LinearMath/btAabbUtil2.h>

namespace smarl::envs::contact {

namespace {
constexpr int kCachedFrames = 4;  // a few compounds per world; the oldest entry makes room

bool same_bits(const btTransform& a, const btTransform& b) {
  for (int r = 0; r < 3; ++r) {
    if (std::memcmp(&a.getBasis()[r][0], &b.getBasis()[r][0], 3 * sizeof(btScalar)) != 0) {
      return false;
    }
  }
  return std::memcmp(&a.getOrigin()[0], &b.getOrigin()[0], 3 * sizeof(btScalar)) == 0;
}
}  // namespace

// This thread's state. A shared library's thread_locals go through __tls_get_addr (the general
// dynamic model: 14 calls in child_frames when each variable was its own, 1.2% of a
// ReverseTransport step), so the state is one heap object reached through an initial-exec pointer
// (one load from the thread pointer; 8 bytes, which also fits the static TLS a later dlopen gets).
struct CompoundPairAlgorithm::ThreadState {
  Calls calls;
  // The collision-detection passes open on this thread, and the current one's number (changed
  // when a pass opens and when it closes, so frames formed in one pass are never taken in
  // another).
  int open_passes = 0;
  uint64_t pass_number = 0;
  // processCollision calls of this class on the thread's stack: a compound child of a compound
  // runs one inside its parent's child loop, and must not replace the parent's frames in the cache.
  int nesting = 0;
  ChildFrames frames[kCachedFrames];
  int next_frames = 0;
};

namespace {
[[gnu::tls_model("initial-exec")]] thread_local CompoundPairAlgorithm::ThreadState* t_state =
    nullptr;

CompoundPairAlgorithm::ThreadState& thread_state() {
  if (t_state == nullptr) {
    // Owned (and freed at thread exit) by a thread_local read only here.
    thread_local std::unique_ptr<CompoundPairAlgorithm::ThreadState> owner =
        std::make_unique<CompoundPairAlgorithm::ThreadState>();
    t_state = owner.get();
  }
  return *t_state;
}
}  // namespace

CompoundPairAlgorithm::Calls CompoundPairAlgorithm::calls_on_this_thread() {
  return thread_state().calls;
}

CompoundPairAlgorithm::CollisionPass::CollisionPass() {
  ThreadState& s = thread_state();
  ++s.open_passes;
  ++s.pass_number;
}

CompoundPairAlgorithm::CollisionPass::~CollisionPass() {
  ThreadState& s = thread_state();
  --s.open_passes;
  ++s.pass_number;
}

const CompoundPairAlgorithm::ChildFrames& CompoundPairAlgorithm::child_frames(
    const btCollisionObjectWrapper* compound_wrap, int n, ChildFrames& scratch) {
  ThreadState& s = thread_state();
  const auto* compound = static_cast<const btCompoundShape*>(compound_wrap->getCollisionShape());
  const btTransform& compound_transform = compound_wrap->getWorldTransform();
  const bool cached = s.open_passes > 0 && s.nesting == 1;
  if (cached) {
    for (const ChildFrames& e : s.frames) {
      if (e.pass == s.pass_number && e.object == compound_wrap->getCollisionObject() &&
          e.shape == compound && e.children == n &&
          same_bits(e.compound_transform, compound_transform)) {
        ++s.calls.child_frames_reused;
        return e;
      }
    }
  }
  ChildFrames& e = cached ? s.frames[s.next_frames] : scratch;
  if (cached) s.next_frames = (s.next_frames + 1) % kCachedFrames;
  e.pass = cached ? s.pass_number : 0;  // a pass's number is never 0
  e.object = compound_wrap->getCollisionObject();
  e.shape = compound;
  e.children = n;
  e.compound_transform = compound_transform;
  for (int i = 0; i < n; ++i) {
    e.transform[i] = compound_transform * compound->getChildTransform(i);
    compound->getChildShape(i)->getAabb(e.transform[i], e.min[i], e.max[i]);
  }
  return e;
}

CompoundPairAlgorithm::CompoundPairAlgorithm(const btCollisionAlgorithmConstructionInfo& info,
                                             const btCollisionObjectWrapper* body0,
                                             const btCollisionObjectWrapper* body1, bool swapped)
    : btCompoundCollisionAlgorithm(info, body0, body1, swapped) {}

btCollisionAlgorithm* CompoundPairAlgorithm::CreateFunc::CreateCollisionAlgorithm(
    btCollisionAlgorithmConstructionInfo& info, const btCollisionObjectWrapper* body0,
    const btCollisionObjectWrapper* body1) {
  void* memory = info.m_dispatcher1->allocateCollisionAlgorithm(sizeof(CompoundPairAlgorithm));
  return new (memory) CompoundPairAlgorithm(info, body0, body1, compound_is_body1);
}

void CompoundPairAlgorithm::refresh_child_manifolds(btManifoldResult* result) {
  for (int i = 0; i < m_childCollisionAlgorithms.size(); ++i) {
    if (!m_childCollisionAlgorithms[i]) continue;
    manifolds_.resize(0);
    m_childCollisionAlgorithms[i]->getAllContactManifolds(manifolds_);
    for (int m = 0; m < manifolds_.size(); ++m) {
      if (manifolds_[m]->getNumContacts() == 0) continue;
      result->setPersistentManifold(manifolds_[m]);
      result->refreshContactPoints();
      result->setPersistentManifold(nullptr);
    }
  }
  manifolds_.resize(0);
}

void CompoundPairAlgorithm::processCollision(const btCollisionObjectWrapper* body0,
                                             const btCollisionObjectWrapper* body1,
                                             const btDispatcherInfo& dispatch_info,
                                             btManifoldResult* result) {
  const btCollisionObjectWrapper* compound_wrap = m_isSwapped ? body1 : body0;
  const btCollisionObjectWrapper* other_wrap = m_isSwapped ? body0 : body1;
  const auto* compound = static_cast<const btCompoundShape*>(compound_wrap->getCollisionShape());
  const int n = m_childCollisionAlgorithms.size();
  if (compound->getDynamicAabbTree() != nullptr ||
      compound->getUpdateRevision() != m_compoundShapeRevision ||
      result->m_closestPointDistanceThreshold != 0 || n > kMaxChildren ||
      gCompoundChildShapePairCallback != nullptr) {
    btCompoundCollisionAlgorithm::processCollision(body0, body1, dispatch_info, result);
    return;
  }
  if (n == 0) return;
  ThreadState& s = thread_state();
  ++s.calls.own_path;
  struct Nested {
    explicit Nested(int& n) : nesting(n) { ++nesting; }
    ~Nested() { --nesting; }
    int& nesting;
  } nested(s.nesting);
  if (m_isSwapped) ++s.calls.compound_second;
  refresh_child_manifolds(result);

  // The other body's AABB and each child's world transform and AABB, once (the children's shared
  // with the compound's other pairs of this pass). With a zero distance threshold Bullet's overlap
  // test and its later "still overlapping" test see these same values.
  btVector3 other_min, other_max;
  other_wrap->getCollisionShape()->getAabb(other_wrap->getWorldTransform(), other_min, other_max);
  ChildFrames scratch;
  const ChildFrames& frames = child_frames(compound_wrap, n, scratch);
  const btTransform* child_transform = frames.transform;
  const btVector3* child_min = frames.min;
  const btVector3* child_max = frames.max;
  const btCollisionObject* compound_object = compound_wrap->getCollisionObject();
  for (int i = 0; i < n; ++i) {
    const btCollisionShape* child = compound->getChildShape(i);
    if (!TestAabbAgainstAabb2(child_min[i], child_max[i], other_min, other_max)) continue;

    // As Bullet's btCompoundLeafCallback::ProcessChildShape: the child stands in for the compound
    // in the result while its algorithm runs.
    const btCollisionObjectWrapper child_wrap(compound_wrap, child, compound_object,
                                              child_transform[i], -1, i);
    if (!m_childCollisionAlgorithms[i]) {
      m_childCollisionAlgorithms[i] = m_dispatcher->findAlgorithm(
          &child_wrap, other_wrap, m_sharedManifold, BT_CONTACT_POINT_ALGORITHMS);
    }
    const bool compound_is_result_body0 = result->getBody0Internal() == compound_object;
    const btCollisionObjectWrapper* saved;
    if (compound_is_result_body0) {
      saved = result->getBody0Wrap();
      result->setBody0Wrap(&child_wrap);
      result->setShapeIdentifiersA(-1, i);
    } else {
      saved = result->getBody1Wrap();
      result->setBody1Wrap(&child_wrap);
      result->setShapeIdentifiersB(-1, i);
    }
    m_childCollisionAlgorithms[i]->processCollision(&child_wrap, other_wrap, dispatch_info, result);
    if (compound_is_result_body0) {
      result->setBody0Wrap(saved);
    } else {
      result->setBody1Wrap(saved);
    }
  }

  // Children whose AABB no longer overlaps the other body lose their algorithm (and manifold).
  for (int i = 0; i < n; ++i) {
    btCollisionAlgorithm* algorithm = m_childCollisionAlgorithms[i];
    if (!algorithm || TestAabbAgainstAabb2(child_min[i], child_max[i], other_min, other_max)) {
      continue;
    }
    algorithm->~btCollisionAlgorithm();
    m_dispatcher->freeCollisionAlgorithm(algorithm);
    m_childCollisionAlgorithms[i] = nullptr;
  }
}

}  // namespace smarl::envs::contact
