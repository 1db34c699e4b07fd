"""Placing an obstacle at a gap (gripper_twin/fe/placement.py), 2-D and 3-D: against the closed-form position over
the undeformed finger (the top face y = h), and a one-line refusal for an object that never comes over the faces."""
import numpy as np
import pytest

from gripper_twin.errors import ParameterError
from gripper_twin.fe.contact_solver import ContactCantilever
from gripper_twin.fe.contact_solver3d import ContactFinger3D
from gripper_twin.fe.obstacles import Circle, circle_mm
from gripper_twin.fe.obstacles3d import Prism, Sphere
from gripper_twin.fe.params import Geometry, Model, SolverSettings
from gripper_twin.fe.placement import place_at_gap


def beam2d():
    return ContactCantilever(Model(geometry=Geometry(length=4.0, h_N=0.0), solver=SolverSettings(mesh=(4, 1, 1))),
                             None)


def beam3d():
    return ContactFinger3D(Model(geometry=Geometry(length=4.0, h_N=0.0, width=1.0),
                                 solver=SolverSettings(dimension=3, mesh=(4, 1, 1, 1))))


@pytest.mark.parametrize("make, ob", [(beam2d, Circle(4.0, 9.0, 0.5)), (beam3d, Prism(Circle(4.0, 9.0, 0.5))),
                                      (beam3d, Sphere(4.0, 9.0, 0.5))])
def test_placed_over_the_flat_top_face_at_the_closed_form_height(make, ob):
    """Centred over the tip corner (x = l, y = h; a face point of every rule) of the undeformed finger, a round
    object of radius r at gap g has its centre at y = 1 + r + g (h)."""
    c = make()
    placed = place_at_gap(c, ob, np.zeros(c.ndof), 0.1)
    assert placed.cx == ob.cx and placed.cy == pytest.approx(1.0 + 0.5 + 0.1, abs=1e-9)


@pytest.mark.parametrize("make", [beam2d, beam3d])
def test_an_object_beyond_the_tip_is_refused_in_one_line(make):
    """Moving along y never brings an object 196 h beyond the tip over the faces: one line naming it (not the
    shape's own out-of-range centre, as the 2-D placement did before)."""
    c = make()
    ob = circle_mm(10.0, (1000.0, 10.0))
    ob = ob if make is beam2d else Prism(ob)
    with pytest.raises(ParameterError, match=r"cannot place the cylinder D = 10 mm at \(1e\+03, 10\) mm.* does not "
                                             "come over") as e:
        place_at_gap(c, ob, np.zeros(c.ndof), 0.0)
    assert "\n" not in str(e.value)
