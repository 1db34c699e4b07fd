import time, numpy as np, rerun as rr
from gripper_twin.replay.sim import _archetype, Geom, _xyzw
s = rr.RecordingStream("x"); s.save("/tmp/y.rrd")
g = Geom("b", "box", (0.01, 0.02, 0.03), body="obj")
N=200
t=time.perf_counter()
for i in range(N): a=_archetype(rr, g)
print("archetype", (time.perf_counter()-t)/N*1e3, "ms")
t=time.perf_counter()
for i in range(N): s.log(f"g{i}", a, static=True)
print("log", (time.perf_counter()-t)/N*1e3, "ms")
P=np.random.rand(95,3); Q=np.random.rand(95,4)
t=time.perf_counter()
for i in range(N): c=rr.Transform3D.columns(translation=P, quaternion=Q)
print("T.columns", (time.perf_counter()-t)/N*1e3)
idx=[rr.TimeColumn("frame", sequence=np.arange(95)), rr.TimeColumn("sim_time", duration=np.arange(95)*0.01)]
t=time.perf_counter()
for i in range(N): idx=[rr.TimeColumn("frame", sequence=np.arange(95)), rr.TimeColumn("sim_time", duration=np.arange(95)*0.01)]
print("TimeColumn", (time.perf_counter()-t)/N*1e3)
t=time.perf_counter()
for i in range(N): s.send_columns(f"b{i}", indexes=idx, columns=c)
print("send", (time.perf_counter()-t)/N*1e3)
t=time.perf_counter()
for i in range(N): c=rr.Scalars.columns(scalars=P[:,0])
print("S.columns", (time.perf_counter()-t)/N*1e3)
