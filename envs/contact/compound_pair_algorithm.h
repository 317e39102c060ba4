// Bullet's compound-shape collision algorithm without its repeated work, for a compound without a
// child AABB tree (PlanarWorld's hollow box: 4 box children) against a convex body.
//
// For every pair and substep, btCompoundCollisionAlgorithm forms each child's world transform and
// AABB, and the other body's AABB, once per child while it looks for overlaps, and then again
// (other AABB included) for every child that has an algorithm while it drops the ones that no
// longer overlap. In ReverseTransport, whose agents are inside the hollow box, that compound pass
// was 38% of a Bullet step (perf, call graph). This algorithm forms each of them once per pair and
// substep and otherwise does what Bullet's does, in the same order: the same manifold refreshes,
// child algorithms made and dropped at the same moments (so the same manifolds, in the same order
// in the dispatcher), the same child calls. The bodies move bit for bit as with Bullet's algorithm
// (tests/envs/planar_world_test.cc, kPlanar against kStock). One difference no convex pair sees:
// the child wrappers carry no pre-transform (Bullet's do; only soft bodies read it).
//
// Where that does not hold it calls Bullet's own processCollision: a compound with a child AABB
// tree, a changed compound (Bullet rebuilds its child algorithms), a closest-points query (a
// non-zero distance threshold), more than kMaxChildren children, or a child-pair callback set.
//
// Within one collision-detection pass (a CollisionPass on the thread, which PlanarDynamicsWorld
// opens around each of its passes) the children's world transforms and AABBs depend only on the
// compound's world transform, so the compound's pairs after its first share them (ReverseTransport:
// the four agents inside the hollow box make four pairs with it at every substep). Outside a pass
// (a contact test, another world) every pair forms its own.
#pragma once

#include <cstdint>

#include <BulletCollision/CollisionDispatch/btCollisionCreateFunc.h>
#include <BulletCollision/CollisionDispatch/btCompoundCollisionAlgorithm.h>

namespace smarl::envs::contact {

class CompoundPairAlgorithm : public btCompoundCollisionAlgorithm {
 public:
  static constexpr int kMaxChildren = 8;

  CompoundPairAlgorithm(const btCollisionAlgorithmConstructionInfo& info,
                        const btCollisionObjectWrapper* body0,
                        const btCollisionObjectWrapper* body1, bool swapped);

  void processCollision(const btCollisionObjectWrapper* body0,
                        const btCollisionObjectWrapper* body1,
                        const btDispatcherInfo& dispatch_info, btManifoldResult* result) override;

  // Pairs processed by this algorithm's own path (not Bullet's) on the calling thread, and those
  // of them with the compound as the pair's second body: counters for tests.
  // child_frames_reused: own-path pairs that took the children's frames from an earlier pair.
  struct Calls {
    int64_t own_path = 0, compound_second = 0, child_frames_reused = 0;
  };
  static Calls calls_on_this_thread();

  // Marks one collision-detection pass on the calling thread (RAII): the compounds' child frames
  // formed in it are shared by their pairs until it ends. A compound moved within the pass is seen
  // (the key holds its world transform's bits); a compound's children must not change while it is
  // open (Bullet's updateChildTransform and setLocalScaling leave its update revision as it was).
  class CollisionPass {
   public:
    CollisionPass();
    ~CollisionPass();
    CollisionPass(const CollisionPass&) = delete;
    CollisionPass& operator=(const CollisionPass&) = delete;
  };

  // Register with btCollisionDispatcher::registerCollisionCreateFunc for (compound, other) and
  // (other, compound) in place of Bullet's compound create functions.
  struct CreateFunc : btCollisionAlgorithmCreateFunc {
    // compound_is_body1: the pair is (other, compound), Bullet's SwappedCreateFunc.
    explicit CreateFunc(bool compound_is_body1) : compound_is_body1(compound_is_body1) {}
    btCollisionAlgorithm* CreateCollisionAlgorithm(btCollisionAlgorithmConstructionInfo& info,
                                                   const btCollisionObjectWrapper* body0,
                                                   const btCollisionObjectWrapper* body1) override;
    bool compound_is_body1;
  };

 private:
  // Bullet's refresh of every child manifold that has contact points, before the children's tests.
  void refresh_child_manifolds(btManifoldResult* result);

  // Each child's world transform and AABB for the compound at its wrapper's world transform: the
  // pass's shared entry, or scratch filled outside a pass and in a nested compound's call.
  struct ChildFrames {
    // The key: the pass, the compound (object, shape, child count), its world transform's bits.
    uint64_t pass = 0;
    const btCollisionObject* object = nullptr;
    const btCollisionShape* shape = nullptr;
    int children = 0;
    btTransform compound_transform;
    btTransform transform[kMaxChildren];
    btVector3 min[kMaxChildren], max[kMaxChildren];
  };
  static const ChildFrames& child_frames(const btCollisionObjectWrapper* compound_wrap, int n,
                                         ChildFrames& scratch);

  btManifoldArray manifolds_;  // scratch of refresh_child_manifolds, kept to reuse its storage

 public:
  struct ThreadState;  // the .cc's per-thread counters, pass and frame cache
};

}  // namespace smarl::envs::contact
