"""Plot functions: ControlPlot, the given axes, paper numbering, shading."""

import matplotlib

matplotlib.use("Agg")
import control as ct  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import ctrl_pwa as cp  # noqa: E402


def strips():
    m0 = ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])
    m1 = ct.ss([[0.0]], [[2.0]], [[1.0]], [[0.0]])
    return cp.PWASystem([m0, m1, m0], [([[-1.0]], [0.0]),
                                       ([[1.0], [-1.0]], [0.0, -1.0]),
                                       ([[1.0]], [1.0])])


@pytest.mark.parametrize("base, expect", [(1, ["1", "2", "3"]),
                                          (0, ["0", "1", "2"])])
def test_partition_labels_paper_numbering(base, expect):
    fig, ax = plt.subplots()
    cplt = strips().plot_partition(ax=ax, bounds=((-2, 2), (-1, 1)),
                                   index_base=base)
    assert isinstance(cplt, ct.ControlPlot) and cplt.axes[0, 0] is ax
    assert cplt.figure is fig
    assert [t.get_text() for t in ax.texts] == expect
    plt.close(fig)
    with pytest.raises(cp.ModelError, match="index_base"):
        strips().plot_partition(index_base=2)


def test_hybrid_response_plot_shades_each_mode_visit():
    sys = strips()
    r = sys.simulate(2.0, [-0.5], inputs=1.0)    # x' = 1, 2, 1 -> 0.5, 1.0
    t_sw = [sw.time for sw in r.switches]
    assert t_sw == pytest.approx([0.5, 1.0], abs=1e-9)
    fig, ax = plt.subplots()
    cplt = r.plot(ax=ax)
    assert isinstance(cplt, ct.ControlPlot) and cplt.axes[0, 0] is ax
    assert [p.get_label() for p in ax.patches] == ["mode 1", "mode 2",
                                                   "mode 3"]
    spans = [p.get_x() for p in ax.patches]
    widths = [p.get_width() for p in ax.patches]
    np.testing.assert_allclose(spans, [0.0, 0.5, 1.0], atol=1e-9)
    np.testing.assert_allclose(widths, [0.5, 0.5, 1.0], atol=1e-9)
    # the line is the output y = x
    (line,) = cplt.lines[0, 0]
    np.testing.assert_allclose(line.get_ydata(), r.outputs.reshape(-1))
    plt.close(fig)


def test_response_plots_return_controlplot_on_given_axes():
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.0)
    resp = asim.simulate(0.5, case.x1_0, case.x2_0, case.ubar)
    fig, axs = plt.subplots(1, 3)
    outs = [cp.plot_outputs(resp, ax=axs[0], bounds=case.bounds),
            cp.plot_simulation_function(resp, ax=axs[1]),
            cp.plot_bounds(resp, ax=axs[2])]
    for out, ax in zip(outs, axs):
        assert isinstance(out, ct.ControlPlot) and out.axes[0, 0] is ax
        assert all(line.axes is ax for line in out.lines[0, 0])
        assert out.legend is ax.get_legend()
    assert [t.get_text() for t in axs[0].texts] == ["1", "2", "3"]
    # old code that used the result as an Axes still works, with a warning
    with pytest.warns(DeprecationWarning, match="axes\\[0, 0\\]"):
        assert outs[2].get_yscale() == "log"
    plt.close(fig)


def test_hybrid_plot_legend_lists_modes_in_order():
    sys = strips()
    r = sys.simulate(2.0, [1.5], inputs=-1.0)    # visits modes 2, 1, 0
    fig, ax = plt.subplots()
    cplt = r.plot(ax=ax, index_base=0)
    labels = [t.get_text() for t in cplt.legend.get_texts()]
    assert labels == ["y[0]", "mode 0", "mode 1", "mode 2"]
    assert [p.get_label() for p in ax.patches] == ["mode 2", "mode 1",
                                                   "mode 0"]
    plt.close(fig)
