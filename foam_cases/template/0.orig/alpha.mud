/*--------------------------------*- C++ -*----------------------------------*\
  Flume for mudflow-compare: volume fraction of the mud phase (setFields fills the reservoir).
\*---------------------------------------------------------------------------*/
FoamFile
{
    version     2.0;
    format      ascii;
    class       volScalarField;
    object      alpha.mud;
}

dimensions      [0 0 0 0 0 0 0];

internalField   uniform 0;

boundaryField
{
    "(bed|upstreamWall|obstacle|downstreamWall|topWall)"
    {
        type            zeroGradient;
    }
    // Only air comes in through the open boundaries; mud leaves freely.
    atmosphere
    {
        type            inletOutlet;
        inletValue      uniform 0;
        value           uniform 0;
    }
    outflow
    {
        type            inletOutlet;
        inletValue      uniform 0;
        value           uniform 0;
    }
    frontAndBack
    {
        type            empty;
    }
}
