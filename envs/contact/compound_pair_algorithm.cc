#include "envs/contact/compound_pair_algorithm.h"

#include <new>

#include <BulletCollision/CollisionDispatch/btCollisionObjectWrapper.h>
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>
#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <LinearMath/btAabbUtil2.h>

namespace smarl::envs::contact {

namespace {
thread_local CompoundPairAlgorithm::Calls calls;
}  // namespace

CompoundPairAlgorithm::Calls CompoundPairAlgorithm::calls_on_this_thread() { return calls; }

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
  ++calls.own_path;
  if (m_isSwapped) ++calls.compound_second;
  refresh_child_manifolds(result);

  // The other body's AABB and each child's world transform and AABB, once. With a zero distance
  // threshold Bullet's overlap test and its later "still overlapping" test see these same values.
  btVector3 other_min, other_max;
  other_wrap->getCollisionShape()->getAabb(other_wrap->getWorldTransform(), other_min, other_max);
  const btTransform& compound_transform = compound_wrap->getWorldTransform();
  btTransform child_transform[kMaxChildren];
  btVector3 child_min[kMaxChildren], child_max[kMaxChildren];
  const btCollisionObject* compound_object = compound_wrap->getCollisionObject();
  for (int i = 0; i < n; ++i) {
    const btCollisionShape* child = compound->getChildShape(i);
    child_transform[i] = compound_transform * compound->getChildTransform(i);
    child->getAabb(child_transform[i], child_min[i], child_max[i]);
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
