// A shape's AABB at a transform as Bullet's shape computes it, bit for bit, without its virtual
// calls (getAabb, and getMargin inside it), for the shapes a planar world moves and tests often:
// a sphere (btSphereShape::getAabb: the centre +- its margin, the radius) and a box
// (btBoxShape::getAabb: btTransformAabb of its half extents and margin). Returns false, and leaves
// min and max alone, for any other shape type. It goes by the shape type alone: a subclass of
// btSphereShape or btBoxShape that overrides getAabb or getMargin would get its base's AABB (a
// typeid test cost 0.7% of a ReverseTransport step); PlanarWorld makes only Bullet's own classes.
#pragma once

#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <LinearMath/btAabbUtil2.h>

namespace smarl::envs::contact {

inline bool shape_aabb(const btCollisionShape& shape, const btTransform& t, btVector3& min,
                       btVector3& max) {
  switch (shape.getShapeType()) {
    case SPHERE_SHAPE_PROXYTYPE: {
      const btScalar r = static_cast<const btSphereShape&>(shape).getRadius();
      const btVector3 extent(r, r, r);
      min = t.getOrigin() - extent;
      max = t.getOrigin() + extent;
      return true;
    }
    case BOX_SHAPE_PROXYTYPE: {
      const auto& box = static_cast<const btBoxShape&>(shape);
      btTransformAabb(box.getHalfExtentsWithoutMargin(), box.btConvexInternalShape::getMargin(), t,
                      min, max);
      return true;
    }
    default:
      return false;
  }
}

}  // namespace smarl::envs::contact
